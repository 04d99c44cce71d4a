"""The controller's side of the lock-step: it reads x (the plant's ``state``, or the estimator's
inputs ``sensors`` and ``actuator_applied``) and answers each step with its ``actuator_force``;
with the laws ``preview_lq`` and ``mpc``, its inputs are ``qc_controller.preview_loop``'s.

Each answer is on the loop's critical path: messages are taken raw and decoded with the
project's codec, and the force is written raw. One warning call site per stream, since rclpy
throttles per call site.
"""

from qc_common import rclpy_private, topics
from qc_common.cdr import decode_expected
from qc_common.qos import STREAM_PUBLISHER_QOS, STREAM_QOS
from qc_controller.damper_laws import DAMPER_LAWS
from qc_controller.estimator import estimate_fields
from qc_controller.lqg import EstimatedFeedback
from qc_controller.preview_loop import PreviewInputs
from qc_model.conventions import StateConvention, state_vector

__all__ = ['FeedbackLoop']


class FeedbackLoop:
    """``u = -K x`` for each step of ``node``'s plant; ``gains`` and ``convention`` are the K
    and the meaning of x in use, ``estimator`` the Kalman filter used with source ``estimator``."""

    def __init__(self, node, hot_group):
        self._node, self._hot_group = node, hot_group
        self.gains, self.convention = (0.0, 0.0, 0.0, 0.0), StateConvention.ABSOLUTE
        self.estimator = EstimatedFeedback()
        self._force_layout, self._state_layout = topics.actuator_layout(), topics.state_layout()
        self._sensors_layout = topics.sensors_layout()
        force_pub = node.create_publisher(
            topics.JOINT_STATE_TYPE, topics.ACTUATOR_FORCE, STREAM_PUBLISHER_QOS)
        self._estimate_pub = node.create_publisher(
            topics.JOINT_STATE_TYPE, topics.STATE_ESTIMATE, STREAM_PUBLISHER_QOS)
        self._publish_force = rclpy_private.raw_publish(force_pub)
        self.preview = PreviewInputs(node, hot_group, self._send_force)
        self._estimate_readers = rclpy_private.subscription_count(self._estimate_pub)
        self._subscriptions, self.source, self.law = [], None, None
        self._sensed = self._applied = None  # the latest (stamp, values) of each

    def read_source(self, source, law='state_feedback'):
        """Read only the topics x comes from with ``source`` (``state`` or ``estimator``), or
        with the laws ``preview_lq`` and ``mpc`` what they read (``PreviewInputs``)."""
        for subscription in self._subscriptions:
            self._node.destroy_subscription(subscription)
        designing = law in ('preview_lq', 'mpc', *DAMPER_LAWS)
        self.preview.read(designing, sensors=law in DAMPER_LAWS)
        streams = [] if designing else [(topics.STATE, self._on_state)] \
            if source == 'state' else [(topics.SENSORS, self._on_sensors),
                                       (topics.ACTUATOR_APPLIED, self._on_applied)]
        self._subscriptions = [self._node.create_subscription(
            topics.JOINT_STATE_TYPE, topic, callback, STREAM_QOS,
            callback_group=self._hot_group, raw=True) for topic, callback in streams]
        self.source, self.law, self._sensed, self._applied = source, law, None, None

    def _on_state(self, data):
        fields, reason = decode_expected(self._state_layout, data, 'state')
        if fields is None:
            self._node.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
            return
        self._answer(fields[0], state_vector(self.convention, fields[1], fields[2]))

    def _answer(self, stamp, x):
        k = self.gains
        self._send_force(stamp, -(k[0] * x[0] + k[1] * x[1] + k[2] * x[2] + k[3] * x[3]))

    def _send_force(self, stamp, force):
        self._publish_force(self._force_layout.encode(stamp, effort=(force,)))

    # on the estimate: a step is answered once its sensors and applied force are in
    def _on_sensors(self, data):
        fields, reason = decode_expected(self._sensors_layout, data, 'sensors')
        if fields is None:
            self._node.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
            return
        self._sensed = (fields[0], fields[1])
        self._estimate_if_ready()

    def _on_applied(self, data):
        fields, reason = decode_expected(self._force_layout, data, 'actuator_applied')
        if fields is None:
            self._node.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
            return
        self._applied = (fields[0], fields[3][0])
        self._estimate_if_ready()

    def _estimate_if_ready(self):
        if self._sensed is None or self._applied is None \
                or self._sensed[0] != self._applied[0]:
            return
        (stamp, measurement), (_, applied) = self._sensed, self._applied
        self._sensed = self._applied = None
        try:
            xi = self.estimator.estimate(stamp, measurement, applied)
        except ValueError as exc:
            self._node.get_logger().error(f'no estimate: {exc}; answering 0 N',
                                          throttle_duration_sec=1.0)
            xi = None
        x = (0.0, 0.0, 0.0, 0.0) if xi is None else tuple(float(v) for v in xi[:4])
        self._answer(stamp, x)
        if self._estimate_readers():
            positions, velocities = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) if xi is None \
                else estimate_fields(xi)
            self._estimate_pub.publish(self._state_layout.encode(stamp, positions, velocities))
