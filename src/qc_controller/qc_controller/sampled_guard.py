"""What the controller does with the plant's ``dt``: it learns it from each episode's start
report on ``episode_status`` (a plain subscription in the node's default callback group, off
the hot path: one message an episode), designs at it with ``lqr_design: discrete``, and warns
when the K in use is unstable in the loop sampled at it (``qc_controller.sampled_loop``)."""

from std_msgs.msg import String

from qc_common import topics
from qc_common.episode import EpisodeStarted, parse_status
from qc_common.params import parameter_values
from qc_common.written import written
from qc_controller import controller_parameters as parameters
from qc_controller.preview_loop import STATUS_QOS
from qc_controller.sampled_loop import SampledLoopCheck
from qc_model.conventions import parse_convention
from qc_model.vehicle import vehicle_preset

__all__ = ['SampledLoopGuard']


class SampledLoopGuard:
    """The plant's dt for ``node`` (the controller): ``dt``, ``review(values)`` after each
    change of its parameters, ``designed(values)`` for its log."""

    def __init__(self, node):
        self._node, self._check = node, SampledLoopCheck()
        self._assumed_said = False
        # transient local: a controller started while an episode runs learns its dt
        self._subscription = node.create_subscription(String, topics.EPISODE_STATUS,
                                                      self._on_status, STATUS_QOS)

    @property
    def dt(self) -> float:
        """The plant's dt as known [s]."""
        return self._check.dt

    def designed(self, values) -> str:
        """What the log says of a discrete design of ``values`` ('' for any other K)."""
        if not parameters.discrete_design(values):
            return ''
        return f", designed by control.dlqr for the plant's {self._check.where()}"

    def review(self, values) -> None:
        """Warn, once per K and dt, if the K ``values`` use is unstable in the sampled loop
        (no K is in use with the laws that design for the car)."""
        if values['law'] != 'state_feedback':
            return
        if not self._assumed_said and not self._check.announced:
            # said at the first review, once the node has started: a refusal at start is one line
            self._node.get_logger().info(
                f"taking the plant's dt as {self._check.dt:g} s (its default) until an "
                "episode's start report gives the plant's own")
        self._assumed_said = True
        text = self._check.warning(vehicle_preset(values['vehicle']), values['gains'],
                                   parse_convention(values['state_convention']))
        if text:
            self._node.get_logger().warning(text)

    def _on_status(self, msg):
        try:
            status = parse_status(msg.data)
        except ValueError:
            return  # not a report of the plant's
        if isinstance(status, EpisodeStarted) and self._check.heard(status.dt):
            self._new_dt(status.dt)

    def _new_dt(self, dt):
        values = parameter_values(self._node)
        if parameters.discrete_design(values):
            reason = self._redesign(values, dt)
            if not reason:
                return  # the commit of the new gains reviews them
            self._node.get_logger().error(f'no discrete design for dt {dt:g} s ({reason}); K '
                                          f"stays {written(list(values['gains']))}")
        self.review(values)

    def _redesign(self, values, dt) -> str:
        """Set the node's own ``gains`` to the design at ``dt`` (so ``ros2 param get`` shows
        the K in use); '' or why it could not."""
        try:
            results = self._node.set_parameters([parameters.designed_gains(values, dt)])
        except ValueError as exc:
            return str(exc)
        return next((r.reason for r in results if not r.successful), '')
