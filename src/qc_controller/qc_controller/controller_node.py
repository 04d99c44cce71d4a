"""``ros2 run qc_controller controller``: full-state feedback ``u = -K x``, K changeable live.

``gains`` is always the K in use. Setting ``lqr_q_diag``/``lqr_r`` (or, while a design is active,
``vehicle``, ``state_convention`` or ``lqr_design``) redesigns K with ``control.lqr`` and sets
``gains`` in the same request, so ``ros2 param get controller gains`` shows what is applied
(``qc_controller.controller_parameters``). With ``lqr_design: discrete`` the design is
``control.dlqr`` on the car sampled at the plant's dt, redesigned when an episode's start report
gives another; whatever K is in use, a warning says when the loop it closes, sampled at the
plant's dt, is unstable (``qc_controller.sampled_guard``).

``law`` says how the force is computed: ``state_feedback`` (the default, ``u = -K x`` as above)
``preview_lq``, a discrete LQ designed for the car the plant announces in each episode's start
report, with its actuator lag as a state and the plant's ``road_lookahead`` fed forward, on the
cost weighted by ``ride_weights``, or ``mpc``, the same cost over ``mpc_horizon`` steps on OSQP
within the car's force limit, ``mpc_travel_limit`` and no planned lift-off
(``qc_controller.preview_feedback``).

``add`` and ``sh_add`` are a semi-active damper's switching laws, for the damping range the
plant announces, on the state and the ``sensors`` body acceleration
(``qc_controller.damper_laws``).

``state_source`` says what x is: ``state``, the plant's exact state (each ``state`` message is
answered), or ``estimator``: a steady-state Kalman filter's estimate from ``sensors`` and
``actuator_applied`` (``qc_controller.lqg``; each step is answered once both are in), published
on ``state_estimate`` (``qc_controller.feedback_loop``). The node reads only the topics its
source needs, so the plant writes sensors only for a controller (or recorder) that reads them.
The filter's settings (``vehicle``, ``process_noise``, ``sensor_noise``,
``road_corner_frequency``) apply from the next episode; gains at once.
"""

from rclpy.node import Node

from qc_common.node_main import CRITICAL_PATH_POLL_SEC, run_node
from qc_common.params import accept, parameter_values, refuse
from qc_common.written import written
from qc_controller import controller_parameters as parameters
from qc_controller.damper_laws import DAMPER_LAWS
from qc_controller.feedback_loop import FeedbackLoop
from qc_controller.sampled_guard import SampledLoopGuard
from qc_model.conventions import parse_convention


class ControllerNode(Node):
    """Answers each ``state`` message with the ``actuator_force`` for the same stamp."""

    def __init__(self, hot_group):
        super().__init__('controller')
        parameters.declare_parameters(self)
        values = self._values()
        reason = parameters.start_error(values, self._parameter_overrides)
        if reason:
            raise ValueError(reason)
        self._sampled = SampledLoopGuard(self)  # the plant's dt, for the design and its check
        if parameters.design_active(values):
            self.set_parameters([parameters.designed_gains(values, self._sampled.dt)])
        self._loop = FeedbackLoop(self, hot_group)
        self._commit(self._values())
        # pre-set adds the designed gains, on-set validates, post-set commits
        self.add_pre_set_parameters_callback(self._redesign)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(lambda _: self._commit(self._values()))

    def _values(self, changes=()):
        return parameter_values(self, changes)

    def _redesign(self, params):
        # Runs before rclpy checks types: anything odd is left for the on-set check to refuse.
        try:
            values = self._values(params)
            if (parameters.needs_design([p.name for p in params], values)
                    and not parameters.check(values)):
                return list(params) + [parameters.designed_gains(values, self._sampled.dt)]
        except (TypeError, ValueError):
            pass
        return params

    def _validate(self, params):
        names = [p.name for p in params]
        try:
            values = self._values(params)
            reason = parameters.check(values) or parameters.set_error(values, names)
            if not reason and parameters.needs_design(names, values):
                parameters.designed_gains(values, self._sampled.dt)  # says why pre-set failed
            if not reason and values['state_source'] == 'estimator':
                self._loop.estimator.check(*parameters.filter_settings(values))
        except (TypeError, ValueError) as exc:  # e.g. a string where numbers belong
            reason = str(exc)
        return refuse(reason) if reason else accept()

    def _commit(self, values):
        loop = self._loop
        loop.gains = tuple(float(k) for k in values['gains'])
        loop.convention = parse_convention(values['state_convention'])
        loop.estimator.configure(*parameters.filter_settings(values))  # from the next episode
        loop.preview.feedback.configure(values['ride_weights'], parameters.law_settings(values))
        source, law = values['state_source'], values['law']
        if (source, law) != (loop.source, loop.law):
            loop.read_source(source, law)
        estimated = (f' estimated by a Kalman filter (process noise {values["process_noise"]:g} '
                     f'm^2/s, sensor noise {list(values["sensor_noise"])})'
                     if source == 'estimator' else '')
        if law in parameters.DESIGNING_LAWS:
            weights = '' if law in DAMPER_LAWS else \
                f' with ride_weights {written(list(values["ride_weights"]))}'
            self.get_logger().info(f'{law}{weights}{parameters.law_settings(values).describe()}'
                                   ', designed for the car each episode starts on')
            return
        self.get_logger().info(f'u = -K x with K = {written(list(loop.gains))}, x in '
                               f'{loop.convention.value} coordinates'
                               + self._sampled.designed(values) + estimated)
        self._sampled.review(values)


def main(args=None):
    return run_node(ControllerNode, args, poll_sec=CRITICAL_PATH_POLL_SEC,
                    declare=parameters.declare_parameters)


if __name__ == '__main__':
    raise SystemExit(main())
