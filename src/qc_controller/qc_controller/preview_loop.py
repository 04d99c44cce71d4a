"""The ``preview_lq`` law's topics: ``state``, ``road_lookahead`` and ``actuator_applied`` taken
raw, and the plant's start reports (the car it runs), handed to ``PreviewFeedback``, which
pairs them by stamp; each whole step's force goes to ``send(stamp, force)``. After the plant's
end report of an episode, the law's own (``LawReport``) goes out on ``episode_status``."""

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import String

from qc_common import topics
from qc_common.cdr import decode_expected, decode_joint_state
from qc_common.episode import EpisodeFinished, EpisodeStarted, parse_status
from qc_common.qos import EPISODE_QOS, STATUS_PUBLISHER_QOS, STREAM_QOS
from qc_controller.preview_feedback import PreviewFeedback

__all__ = ['PreviewInputs']

# the plant's start reports as it keeps them (transient local): a controller started while an
# episode runs still learns its car
STATUS_QOS = QoSProfile(depth=EPISODE_QOS.depth, reliability=EPISODE_QOS.reliability,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


class PreviewInputs:
    """What the preview law reads on ``node``, while ``read(True)``."""

    def __init__(self, node, hot_group, send):
        self._node, self._hot_group, self._send = node, hot_group, send
        log = node.get_logger()
        self.feedback = PreviewFeedback(log.info, log.error)
        self._state_layout, self._force_layout = topics.state_layout(), topics.actuator_layout()
        self._lookahead_layout = topics.lookahead_layout(0)
        self._sensors_layout = topics.sensors_layout()
        self._subscriptions = []
        self._report_pub = None

    def read(self, on: bool, sensors: bool = False) -> None:
        """Read the law's topics while ``on``, with ``sensors`` too (a switching damper's)."""
        for subscription in self._subscriptions:
            self._node.destroy_subscription(subscription)
        self._subscriptions = []
        if not on:
            return
        self.feedback.reset()
        if self._report_pub is None:
            self._report_pub = self._node.create_publisher(String, topics.EPISODE_STATUS,
                                                           STATUS_PUBLISHER_QOS)
        self._subscriptions = [self._node.create_subscription(
            topics.JOINT_STATE_TYPE, topic, callback, STREAM_QOS, callback_group=self._hot_group,
            raw=True) for topic, callback in ((topics.ROAD_LOOKAHEAD, self._on_lookahead),
                                              (topics.ACTUATOR_APPLIED, self._on_applied),
                                              (topics.STATE, self._on_state))
            + (((topics.SENSORS, self._on_sensors),) if sensors else ())]
        # not on the hot path (whose callbacks take raw bytes): one report per episode
        self._subscriptions.append(self._node.create_subscription(
            String, topics.EPISODE_STATUS, self._on_status, STATUS_QOS))

    def _warn(self, reason):
        self._node.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)

    def _on_state(self, data):
        fields, reason = decode_expected(self._state_layout, data, 'state')
        if fields is None:
            return self._warn(reason)
        self._take(fields[0], 'state', (fields[1], fields[2]))

    def _on_lookahead(self, data):
        # hundreds of heights: read as an array over the bytes where the layout is the last one
        fields = self._lookahead_layout.decode_arrays(data)
        if fields is not None and np.isfinite(fields[1]).all() and np.isfinite(fields[2]).all():
            return self._take(fields[0], 'lookahead', fields[1])
        fields, reason = decode_expected(self._lookahead_layout, data, 'road_lookahead')
        if fields is None:  # another N than the last: the layout of this one
            try:
                steps = len(decode_joint_state(data).name)
            except ValueError:
                steps = len(self._lookahead_layout.names)
            if steps != len(self._lookahead_layout.names):
                self._lookahead_layout = topics.lookahead_layout(steps)
                fields, reason = decode_expected(self._lookahead_layout, data, 'road_lookahead')
        if fields is None:
            return self._warn(reason)
        self._take(fields[0], 'lookahead', fields[1])

    def _on_sensors(self, data):
        fields, reason = decode_expected(self._sensors_layout, data, 'sensors')
        if fields is None:
            return self._warn(reason)
        self._take(fields[0], 'sensors', fields[1][0])

    def _on_applied(self, data):
        fields, reason = decode_expected(self._force_layout, data, 'actuator_applied')
        if fields is None:
            return self._warn(reason)
        self._take(fields[0], 'applied', fields[3][0])

    def _on_status(self, msg):
        try:
            status = parse_status(msg.data)
        except ValueError:
            return  # not a report of the plant's: nothing to design from
        if isinstance(status, EpisodeStarted):
            for stamp, force in self.feedback.on_started(status):
                self._send(stamp, force)
        elif isinstance(status, EpisodeFinished):
            report = self.feedback.on_finished(status)
            if report is not None:
                self._report_pub.publish(String(data=report.to_json()))

    def _take(self, stamp, part, value):
        force = self.feedback.take(stamp, part, value)
        if force is not None:
            self._send(stamp, force)
