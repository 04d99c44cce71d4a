"""``ros2 run qc_controller controller``: full-state feedback ``u = -K x``, K changeable live.

``gains`` is always the K in use. Setting ``lqr_q_diag``/``lqr_r`` (or, while a design is active,
``vehicle`` or ``state_convention``) redesigns K with ``control.lqr`` and sets ``gains`` in the same
request, so ``ros2 param get controller gains`` shows what is applied.

``state_source`` says what x is: ``state``, the plant's exact state (each ``state`` message is
answered), or ``estimator``: a steady-state Kalman filter's estimate from ``sensors`` and
``actuator_applied`` (``qc_controller.lqg``; each step is answered once both are in), published
on ``state_estimate``. The node reads only the topics its source needs, so the plant writes
sensors only for a controller (or recorder) that reads them. The filter's settings
(``vehicle``, ``process_noise``, ``sensor_noise``, ``road_corner_frequency``) apply from the
next episode; gains at once.
"""

from rclpy.node import Node
from rclpy.parameter import Parameter

from qc_common import rclpy_private, topics
from qc_common.cdr import decode_expected
from qc_common.node_main import CRITICAL_PATH_POLL_SEC, run_node
from qc_common.params import (
    accept,
    check_choice,
    check_finite_array,
    declare,
    parameter_values,
    refuse,
)
from qc_common.qos import STREAM_PUBLISHER_QOS, STREAM_QOS
from qc_controller.estimator import DEFAULT_ROAD_CORNER, estimate_fields
from qc_controller.lqg import (
    DEFAULT_PROCESS_NOISE,
    DEFAULT_SENSOR_NOISE,
    STATE_SOURCES,
    EstimatedFeedback,
    check_state_source,
)
from qc_controller.lqr import check_design_request, lqr_gains
from qc_model.conventions import CONVENTIONS, parse_convention, state_vector
from qc_model.ranges import PROCESS_NOISE_RANGE, ROAD_CORNER_RANGE, check_channels
from qc_model.vehicle import PRESETS, vehicle_preset

_DESIGN_INPUTS = ('lqr_q_diag', 'lqr_r', 'vehicle', 'state_convention')


class ControllerNode(Node):
    """Answers each ``state`` message with the ``actuator_force`` for the same stamp."""

    def __init__(self, hot_group):
        super().__init__('controller')
        declare(self, 'gains', [0.0, 0.0, 0.0, 0.0],
                'K in u = -K x [N/m, N s/m, N/m, N s/m]; 4 finite numbers')
        declare(self, 'state_convention', 'absolute', 'what x is', choices=CONVENTIONS)
        declare(self, 'vehicle', 'table1', 'vehicle preset the LQR design uses',
                choices=sorted(PRESETS))
        declare(self, 'lqr_q_diag', [0.0, 0.0, 0.0, 0.0],
                'diagonal of the LQR state weight Q (4 numbers >= 0); with lqr_r > 0 and any '
                'of these > 0, gains are designed by LQR, else used as given')
        declare(self, 'lqr_r', 0.0, 'LQR force weight R [1/N^2]; 0 = no design', 0.0, 1e12)
        declare(self, 'state_source', 'state', 'what x comes from: the plant\'s exact state, '
                'or estimator: a Kalman filter on sensors and the applied force (needs '
                'state_convention deflection: absolute heights cannot be observed)',
                choices=STATE_SOURCES)
        declare(self, 'process_noise', DEFAULT_PROCESS_NOISE,
                "the estimator's road model: intensity of the white noise that drives the road "
                'height (the road rate\'s) [m^2/s] (ISO 8608 class C at 20 m/s: 1.01e-3)',
                *PROCESS_NOISE_RANGE)
        declare(self, 'road_corner_frequency', DEFAULT_ROAD_CORNER,
                "the estimator's road model: corner of the road height's first-order shaping "
                '[rad/s] (2 pi n_min v; ISO 8608 n_min 0.011 cycles/m at 20 m/s: 1.38)',
                *ROAD_CORNER_RANGE)
        declare(self, 'sensor_noise', list(DEFAULT_SENSOR_NOISE),
                "the estimator's sensor noise std "
                '(body_acceleration [m/s^2], wheel_acceleration [m/s^2], '
                'suspension_deflection [m]); 3 numbers > 0')

        reason = self._check(self._values()) or (
            'lqr_q_diag' in self._parameter_overrides
            and check_design_request(self._values()['lqr_q_diag'], self._values()['lqr_r']))
        if reason:
            raise ValueError(reason)
        if self._design_active(self._values()):
            if 'gains' in self._parameter_overrides:
                raise ValueError('give either gains or lqr_q_diag/lqr_r, not both')
            self.set_parameters([self._designed_gains(self._values())])

        self._hot_group = hot_group
        self._force_layout, self._state_layout = topics.actuator_layout(), topics.state_layout()
        self._sensors_layout = topics.sensors_layout()
        self._force_pub = self.create_publisher(
            topics.JOINT_STATE_TYPE, topics.ACTUATOR_FORCE, STREAM_PUBLISHER_QOS)
        self._estimate_pub = self.create_publisher(
            topics.JOINT_STATE_TYPE, topics.STATE_ESTIMATE, STREAM_PUBLISHER_QOS)
        self._publish_force = rclpy_private.raw_publish(self._force_pub)
        self._estimate_readers = rclpy_private.subscription_count(self._estimate_pub)
        self._source_subs, self._source = [], None
        self._sensed = self._applied = None  # the latest (stamp, values) of each
        self._feedback = EstimatedFeedback()
        self._commit(self._values())
        self.add_pre_set_parameters_callback(self._redesign)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(lambda _: self._commit(self._values()))

    # parameters: pre-set adds the designed gains, on-set validates, post-set commits
    def _values(self, changes=()):
        return parameter_values(self, changes)

    @staticmethod
    def _design_active(values) -> bool:
        return any(q > 0.0 for q in values['lqr_q_diag']) and values['lqr_r'] > 0.0

    @staticmethod
    def _designed_gains(values) -> Parameter:
        K = lqr_gains(vehicle_preset(values['vehicle']), values['lqr_q_diag'],
                      values['lqr_r'], parse_convention(values['state_convention']))
        return Parameter('gains', Parameter.Type.DOUBLE_ARRAY, [float(k) for k in K])

    def _needs_design(self, params, values) -> bool:
        names = {p.name for p in params}
        return ('gains' not in names and bool(names & set(_DESIGN_INPUTS))
                and self._design_active(values))

    def _redesign(self, params):
        # Runs before rclpy checks types: anything odd is left for the on-set check to refuse.
        try:
            values = self._values(params)
            if self._needs_design(params, values) and not self._check(values):
                return list(params) + [self._designed_gains(values)]
        except (TypeError, ValueError):
            pass
        return params

    def _check(self, values) -> str:
        reason = (check_finite_array('gains', values['gains'], 4)
                  or check_choice('state_convention', values['state_convention'], CONVENTIONS)
                  or check_choice('vehicle', values['vehicle'], sorted(PRESETS))
                  or check_finite_array('lqr_q_diag', values['lqr_q_diag'], 4))
        if not reason and min(values['lqr_q_diag']) < 0.0:
            reason = f"lqr_q_diag = {list(values['lqr_q_diag'])} must all be >= 0"
        return reason or self._check_estimator(values)

    @staticmethod
    def _check_estimator(values) -> str:
        return (check_state_source(values['state_source'], values['state_convention'])
                or check_channels('sensor_noise', values['sensor_noise'], 0.0, strict=True))

    def _validate(self, params):
        try:
            values = self._values(params)
            reason = self._check(values)
            if not reason and 'lqr_q_diag' in {p.name for p in params}:
                reason = check_design_request(values['lqr_q_diag'], values['lqr_r'])
            if not reason and self._needs_design(params, values):
                self._designed_gains(values)  # the pre-set design failed: this says why
            if not reason and values['state_source'] == 'estimator':
                self._feedback.check(*self._filter_settings(values))
        except (TypeError, ValueError) as exc:  # e.g. a string where numbers belong
            reason = str(exc)
        return refuse(reason) if reason else accept()

    @staticmethod
    def _filter_settings(values) -> tuple:
        return (vehicle_preset(values['vehicle']), values['process_noise'],
                values['sensor_noise'], values['road_corner_frequency'])

    def _commit(self, values):
        self._gains = tuple(float(k) for k in values['gains'])
        self._convention = parse_convention(values['state_convention'])
        source = values['state_source']
        self._feedback.configure(*self._filter_settings(values))  # from the next episode
        if source != self._source:
            self._read_source(source)
        estimated = (f' estimated by a Kalman filter (process noise {values["process_noise"]:g} '
                     f'm^2/s, sensor noise {list(values["sensor_noise"])})'
                     if source == 'estimator' else '')
        self.get_logger().info(f'u = -K x with K = {list(self._gains)}, '
                               f'x in {self._convention.value} coordinates' + estimated)

    def _read_source(self, source):
        for sub in self._source_subs:
            self.destroy_subscription(sub)
        streams = ([(topics.STATE, self._on_state)] if source == 'state' else
                   [(topics.SENSORS, self._on_sensors),
                    (topics.ACTUATOR_APPLIED, self._on_applied)])
        self._source_subs = [self.create_subscription(
            topics.JOINT_STATE_TYPE, topic, callback, STREAM_QOS,
            callback_group=self._hot_group, raw=True) for topic, callback in streams]
        self._source, self._sensed, self._applied = source, None, None

    # lock-step: each answer is on the loop's critical path (one warning call site per
    # stream: rclpy throttles per call site)
    def _on_state(self, data):
        fields, reason = decode_expected(self._state_layout, data, 'state')
        if fields is None:
            self.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
            return
        self._answer(fields[0], state_vector(self._convention, fields[1], fields[2]))

    def _answer(self, stamp, x):
        k = self._gains
        force = -(k[0] * x[0] + k[1] * x[1] + k[2] * x[2] + k[3] * x[3])
        self._publish_force(self._force_layout.encode(stamp, effort=(force,)))

    # lock-step on the estimate: a step is answered once its sensors and applied force are in
    def _on_sensors(self, data):
        fields, reason = decode_expected(self._sensors_layout, data, 'sensors')
        if fields is None:
            self.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
            return
        self._sensed = (fields[0], fields[1])
        self._estimate_if_ready()

    def _on_applied(self, data):
        fields, reason = decode_expected(self._force_layout, data, 'actuator_applied')
        if fields is None:
            self.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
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
            xi = self._feedback.estimate(stamp, measurement, applied)
        except ValueError as exc:
            self.get_logger().error(f'no estimate: {exc}; answering 0 N',
                                    throttle_duration_sec=1.0)
            xi = None
        x = (0.0, 0.0, 0.0, 0.0) if xi is None else tuple(float(v) for v in xi[:4])
        self._answer(stamp, x)
        if self._estimate_readers():
            positions, velocities = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) if xi is None \
                else estimate_fields(xi)
            self._estimate_pub.publish(self._state_layout.encode(stamp, positions, velocities))


def main(args=None):
    return run_node(ControllerNode, args, poll_sec=CRITICAL_PATH_POLL_SEC)


if __name__ == '__main__':
    raise SystemExit(main())
