"""``ros2 run qc_controller controller``: full-state feedback ``u = -K x``, K changeable live.

``gains`` is always the K in use. Setting ``lqr_q_diag``/``lqr_r`` (or, while a design is active,
``vehicle`` or ``state_convention``) redesigns K with ``control.lqr`` and sets ``gains`` in the same
request, so ``ros2 param get controller gains`` shows what is applied.
"""

from rclpy.node import Node
from rclpy.parameter import Parameter

from qc_common import topics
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
from qc_controller.lqr import lqr_gains
from qc_model.conventions import CONVENTIONS, parse_convention, state_vector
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

        reason = self._check(self._values())
        if reason:
            raise ValueError(reason)
        if self._design_active(self._values()):
            if 'gains' in self._parameter_overrides:
                raise ValueError('give either gains or lqr_q_diag/lqr_r, not both')
            self.set_parameters([self._designed_gains(self._values())])
        self._commit(self._values())
        self.add_pre_set_parameters_callback(self._redesign)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(lambda _: self._commit(self._values()))

        self._force_layout = topics.actuator_layout()
        self._state_layout = topics.state_layout()
        self._force_pub = self.create_publisher(
            topics.JOINT_STATE_TYPE, topics.ACTUATOR_FORCE, STREAM_PUBLISHER_QOS)
        self.create_subscription(topics.JOINT_STATE_TYPE, topics.STATE, self._on_state,
                                 STREAM_QOS, callback_group=hot_group, raw=True)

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
        return reason

    def _validate(self, params):
        try:
            values = self._values(params)
            reason = self._check(values)
            if not reason and self._needs_design(params, values):
                self._designed_gains(values)  # the pre-set design failed: this says why
        except (TypeError, ValueError) as exc:  # e.g. a string where numbers belong
            reason = str(exc)
        return refuse(reason) if reason else accept()

    def _commit(self, values):
        self._gains = tuple(float(k) for k in values['gains'])
        self._convention = parse_convention(values['state_convention'])
        self.get_logger().info(f'u = -K x with K = {list(self._gains)}, '
                               f'x in {self._convention.value} coordinates')

    # lock-step
    def _on_state(self, data):
        fields, reason = decode_expected(self._state_layout, data, 'state')
        if fields is None:
            self.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)
            return
        stamp, positions, velocities, _ = fields
        x = state_vector(self._convention, positions, velocities)
        k = self._gains
        force = -(k[0] * x[0] + k[1] * x[1] + k[2] * x[2] + k[3] * x[3])
        self._force_pub.publish(self._force_layout.encode(stamp, effort=(force,)))


def main(args=None):
    return run_node(ControllerNode, args, poll_sec=CRITICAL_PATH_POLL_SEC)


if __name__ == '__main__':
    raise SystemExit(main())
