"""``episode_trajectory`` (docs/topics.md): an ended episode's states and the force taken for
each, in one ``std_msgs/msg/Float64MultiArray`` that rosbags, mcap readers and Foxglove decode
with the standard definition.

The array is row-major, one row per state the plant published, ``COLUMNS`` wide. Its layout
names the episode: ``dim[0]`` is the rows, labelled with the episode's name (as in
``episode_status``); ``dim[1]`` the columns, labelled with ``COLUMNS`` joined by commas.
"""

from array import array

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = ['COLUMNS', 'TRAJECTORY_TYPE', 'read_trajectory', 'trajectory_message']

TRAJECTORY_TYPE = Float64MultiArray
COLUMNS = ('stamp_ns', 'z1', 'z2', 'zr', 'z1_dot', 'z2_dot', 'zr_dot', 'actuator_force')
"""The columns: the state's stamp [ns] (exact as a double below 2^53 ns, 104 days), its
positions z1, z2, zr [m] and velocities [m/s], the actuator force taken for it [N] (NaN: none
came)."""
_COLUMNS_LABEL = ','.join(COLUMNS)


def trajectory_message(episode: str, rows: np.ndarray) -> Float64MultiArray:
    """The message of episode ``episode`` with ``rows`` (shape (n, len(COLUMNS)))."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    n, width = rows.shape
    data = array('d')
    data.frombytes(rows.tobytes())
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=episode, size=n, stride=n * width),
                      MultiArrayDimension(label=_COLUMNS_LABEL, size=width, stride=width)]
    return msg


def read_trajectory(msg):
    """``(episode, rows)`` of a trajectory message; ValueError saying what is wrong with one
    that is not laid out as ``trajectory_message`` lays it out."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[1].label != _COLUMNS_LABEL or dims[1].size != len(COLUMNS):
        raise ValueError('episode_trajectory: the layout is not '
                         f'[<episode> x {len(COLUMNS)}: {_COLUMNS_LABEL}]')
    rows = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.zeros(0)
    if msg.layout.data_offset != 0 or rows.size != dims[0].size * len(COLUMNS):
        raise ValueError(f'episode_trajectory {dims[0].label!r}: {rows.size} values for '
                         f'{dims[0].size} rows of {len(COLUMNS)}')
    return dims[0].label, rows.reshape(dims[0].size, len(COLUMNS))
