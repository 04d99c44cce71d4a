"""The plant's own bag (parameters ``record_bag``, ``record_topics``): what it publishes and
takes, written by ``qc_bag.node_recorder`` with the bytes as on the wire.

The plant records its streams without any DDS reader of its own: it hands the bag the copies it
keeps of what it sends and takes (``qc_plant.copies``), so the bag holds what ``ros2 run qc_bag
record`` of the same topics holds.
"""

import os

from qc_bag.bag_writer import BagWriterError
from qc_bag.node_recorder import NodeRecorder, offered_profile
from qc_common import topics
from qc_common.node_main import closing_logger
from qc_common.startup import BadInput, check_output
from qc_plant.copies import TYPES

__all__ = ['DEFAULT_RECORD_TOPICS', 'PlantRecording', 'check_record_bag', 'check_record_topics']

DEFAULT_RECORD_TOPICS = topics.RECORDED_TOPICS
"""What the main job records: the same as its external recorder would."""


def check_record_topics(names) -> str:
    """'' if every name is recordable, else a reason naming the first that is not."""
    for name in names:
        if name not in TYPES:
            return (f'record_topics: {name!r} is not one the plant can record; allowed: '
                    + ', '.join(TYPES))
    return ''


def check_record_bag(path) -> str:
    """'' if ``path`` is empty (off) or a bag directory the plant can create, else why not
    (an existing path, even an empty folder, is refused: the bag is a new directory)."""
    if not path:
        return ''
    if os.path.lexists(path):
        return (f'record_bag {path!r} exists already; name a new directory (a bag is never '
                'written into or over what exists)')
    try:
        check_output(path, 'record_bag', directory=True)
    except BadInput as exc:
        return str(exc)
    return ''


class PlantRecording:
    """One open bag of the plant's copies of ``names`` (relative topic names): a sink that
    takes and produces them.

    Each topic's offered QoS is read from the graph when its first message is written, as
    ``ros2 bag record`` reads it, so the two recorders' metadata agree.
    """

    def __init__(self, node, path, names, custom_data=None):
        self.takes = self.produces = frozenset(names)
        self.failure = ''  # why the bag stopped being written, if it did
        self._node = node
        # the node knows relative names; the bag gets the resolved ones
        self._full = {name: node.resolve_topic_name(name) for name in self.takes}
        table = {self._full[name]: (TYPES[name], self._offered(self._full[name]))
                 for name in self.takes}
        try:
            self._recorder = NodeRecorder(path, table, custom_data)
        except BagWriterError as exc:
            raise ValueError(f'record_bag {path!r}: {exc}') from None
        self.path = self._recorder.path

    def _offered(self, full_name):
        def profiles():
            return [offered_profile(e.qos_profile)
                    for e in self._node.get_publishers_info_by_topic(full_name)]
        return profiles

    def record(self, name, data, log_time):
        """Keep the serialized bytes ``data`` of a message on ``name`` (if it is recorded)."""
        if name in self.takes and not self.failure:
            self._recorder.record(self._full[name], data, log_time)

    def write_pending(self, now=False):
        """Write what is kept to the file (``now`` changes nothing: the bag writes it all).
        A write that fails (a full disk) stops the bag, said once in the log; the plant runs
        on, and what was written before stays readable."""
        if self.failure:
            return
        try:
            self._recorder.write_pending()
        except (OSError, BagWriterError) as exc:
            self._fail(exc)

    def _fail(self, exc):
        self.failure = f'{type(exc).__name__}: {exc}'
        closing_logger(self._node).error(f'record_bag {self.path}: {self.failure}; no more is '
                                         'written to it')

    @property
    def message_count(self) -> int:
        return self._recorder.message_count

    def close(self):
        try:
            self._recorder.close()
        except (OSError, BagWriterError) as exc:
            self._fail(exc)
