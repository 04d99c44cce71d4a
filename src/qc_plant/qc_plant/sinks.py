"""Where the plant's copies go: its own bag (``record_bag``) and the live view's tap
(``stream_tap``), attached to and detached from its ``Copies`` as they come and go."""

from std_msgs.msg import UInt8MultiArray

from qc_common import topics
from qc_common.node_main import closing_logger
from qc_common.qos import EPISODE_QOS
from qc_plant.copies import Copies
from qc_plant.live_tap import LiveTap
from qc_plant.recording import PlantRecording

__all__ = ['PlantSinks', 'TAP_ATTACHED']

TAP_ATTACHED = 'the live view reads stream_tap: feeding it'
"""What the log says once the plant feeds the live view's tap."""


class PlantSinks:
    """The bag and the tap of ``node``; ``copies`` is what the publishing code hands messages
    to."""

    def __init__(self, node, hot_group):
        self._node = node
        self.copies = Copies(node, hot_group)
        self._tap_pub = node.create_publisher(UInt8MultiArray, topics.STREAM_TAP, EPISODE_QOS)
        self._recording = self._tap = None
        self.bag_change_waits = False  # record_bag set during an episode: applied at its end

    def switch_recording(self, path, names):
        """Close the bag being written, if any, and open ``path`` ('' none) of topics
        ``names``: the new one first, so a path that cannot be written (made meanwhile by
        someone else) leaves the old one open."""
        self.bag_change_waits = False
        recording = None
        log = self._node.get_logger()
        if path:
            try:
                recording = PlantRecording(self._node, path, names,
                                           {'qc.plant.record_topics': ','.join(names)})
            except ValueError as exc:
                log.error(f'not recording: {exc}')
                return
        self.close_recording()
        if recording is not None:
            self._recording = recording
            self.copies.attach(recording)
            log.info(f'recording {", ".join(names)} to {recording.path}')

    def close_recording(self):
        recording, self._recording = self._recording, None
        if recording is not None:
            self.copies.detach(recording)
            closing_logger(self._node).info(
                f'recorded {recording.message_count} messages to {recording.path}'
                + (f' ({recording.failure})' if recording.failure else ''))

    def follow_tap(self):
        """Feed the live view's tap while someone reads it (qc_plant.live_tap)."""
        readers = self._tap_pub.get_subscription_count()
        if readers and self._tap is None:
            self._tap = LiveTap(self._node, self._tap_pub)
            self.copies.attach(self._tap)
            self._node.get_logger().info(TAP_ATTACHED)
        elif not readers and self._tap is not None:
            self.copies.detach(self._tap)
            self._tap = None
            self._node.get_logger().info('the live view stopped reading stream_tap')

    def tend(self):
        """Now and then: follow the tap's readers, write what the sinks hold."""
        self.follow_tap()
        self.copies.write_pending()

    def close(self):
        self.close_recording()
        if self._tap is not None:
            self.copies.detach(self._tap)
            self._tap = None
