"""Recorded roads: a road height profile read from a CSV file or from a bag's ``road_profile``.

CSV: a header row naming the columns, ``time,height`` (s, m) or ``distance,height`` (m, m; driven
at the road's ``speed``), then one row per sample, in increasing time or distance. Bag: a rosbag2
directory or ``.mcap`` file; the first episode (from stamp 0 until the stamps start over) of the
first topic named ``road_profile`` (in any namespace) is taken. Between samples the road is
linear; before the first and after the last it keeps their height.
"""

import csv
from functools import lru_cache
import os

import numpy as np

from qc_common.startup import input_file_problem

__all__ = ['MAX_ROAD_FILE_BYTES', 'load_road']

MAX_ROAD_FILE_BYTES = 256 * 2 ** 20
"""Largest road file read (an hour of a 1 kHz road as CSV is about 80 MB)."""


def load_road(path: str, speed: float):
    """``(time [s], height [m])`` of the recorded road at ``path``; ValueError naming what is
    wrong with the file."""
    if not path:
        raise ValueError("profile 'file' needs file = the path of a CSV file or a bag")
    problem = input_file_problem(path, MAX_ROAD_FILE_BYTES, folder_allowed=True)
    if problem:
        raise ValueError(f'file = {path!r} {problem}: name a CSV file or a bag')
    return _load(path, os.stat(path).st_mtime_ns, float(speed))


@lru_cache(maxsize=8)
def _load(path, _mtime, speed):
    is_bag = os.path.isdir(path) or path.endswith('.mcap')
    time, height = _from_bag(path) if is_bag else _from_csv(path, speed)
    if time.size < 2 or not (np.diff(time) > 0).all() or not np.isfinite(height).all():
        raise ValueError(f'file = {path!r} needs at least 2 samples, strictly increasing in '
                         'time or distance, with finite heights')
    for array in (time, height):
        array.flags.writeable = False
    return time, height


def _from_csv(path, speed):
    try:
        with open(path, newline='', encoding='utf-8') as f:
            rows = list(csv.reader(f))
        header = [name.strip().lower() for name in rows[0]]
        if header[:2] not in (['time', 'height'], ['distance', 'height']):
            raise ValueError(f'its header is {rows[0]}; expected time,height or '
                             'distance,height')
        values = np.array([[float(v) for v in row[:2]] for row in rows[1:] if row],
                          dtype=float).reshape(-1, 2)
    # csv.Error: e.g. a field above csv's limit of 131 072 characters
    except (OSError, IndexError, ValueError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f'file = {path!r} is not a road CSV: {exc}') from None
    time = values[:, 0] / speed if header[0] == 'distance' else values[:, 0]
    return time, values[:, 1]


def _from_bag(path):
    # qc_bag reads every bag of the tree: bag directories, bare and truncated .mcap files.
    from qc_bag.bag_reader import open_bag
    from qc_common.cdr import decode_joint_state
    from qc_common.topics import JOINT_STATE_TYPE_NAME, ROAD_NAMES

    try:
        bag = open_bag(path)
        topic = next((name for name in bag.topics if name.rpartition('/')[2] == 'road_profile'),
                     None)
        if topic is None:
            raise ValueError(f'file = {path!r} has no road_profile topic; its topics: '
                             + (', '.join(bag.topics) or 'none'))
        if bag.topics[topic].type != JOINT_STATE_TYPE_NAME:
            raise ValueError(f'file = {path!r}: {topic} is of type {bag.topics[topic].type}; '
                             f'a road is {JOINT_STATE_TYPE_NAME}')
        times, heights = [], []
        for _, _, _, data in bag.messages(topics=[topic]):
            decoded = decode_joint_state(data)
            if decoded.name != ROAD_NAMES or len(decoded.position) != 1:
                raise ValueError(f'file = {path!r}: {topic} has a message with names '
                                 f'{list(decoded.name)} and {len(decoded.position)} positions; '
                                 f'a road sample has names {list(ROAD_NAMES)} and 1 position')
            if times and decoded.stamp_ns <= times[-1]:
                if decoded.stamp_ns == 0:  # the next episode starts
                    break
                continue  # a sample sent again
            times.append(decoded.stamp_ns)
            heights.append(decoded.position[0])
    except ValueError as exc:
        message = str(exc)
        raise ValueError(message if message.startswith('file = ')
                         else f'file = {path!r} is not a readable bag: {message}') from None
    return np.array(times, dtype=float) * 1e-9, np.array(heights, dtype=float)
