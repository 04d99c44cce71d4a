"""``ros2 run qc_plant plant``: the quarter car, integrated exactly, lock-step, time master."""

from dataclasses import dataclass
import itertools
import time
import uuid

from rclpy.node import Node
from std_msgs.msg import String

from qc_common import topics
from qc_common.cdr import all_finite, decode_expected, encode_time
from qc_common.episode import EpisodeFinished, EpisodeStarted, Outcome, RoadRequest
from qc_common.node_main import CRITICAL_PATH_POLL_SEC, run_node
from qc_common.params import accept, check_choice, declare, parameter_values, refuse
from qc_common.qos import EPISODE_QOS, STATUS_PUBLISHER_QOS, STREAM_PUBLISHER_QOS, STREAM_QOS
from qc_plant.discretize import discretize
from qc_plant.lockstep import LockstepEpisode
from qc_plant.model import ROAD_INPUTS, quarter_car
from qc_plant.vehicle import PHYSICAL_FIELDS, PRESETS, VehicleParameters, vehicle_from_parameters

_PHYSICAL_DESCRIPTIONS = {
    'sprung_mass': 'M1, body mass on this wheel [kg]',
    'unsprung_mass': 'M2, wheel mass [kg]',
    'suspension_stiffness': 'k1, suspension spring [N/m]',
    'tire_stiffness': 'k2, tyre stiffness [N/m]',
    'suspension_damping': 'b1, suspension damper [N s/m]',
    'tire_damping': 'b2, tyre damping [N s/m]',
}


@dataclass(frozen=True)
class PlantSettings:
    """What one episode is run with; read from the parameters when an episode starts."""

    vehicle: VehicleParameters
    preset: str
    dt: float
    duration: float
    real_time_factor: float
    input_timeout: float
    divergence_limit: float
    autostart: bool
    road_preview: int
    road_input: str
    road_force_gain: float


def settings_from(values: dict) -> PlantSettings:
    """Build the settings from parameter values; ValueError names what is wrong."""
    reason = (check_choice('vehicle', values['vehicle'], sorted(PRESETS))
              or check_choice('road_input', values['road_input'], ROAD_INPUTS))
    if reason:
        raise ValueError(reason)
    vehicle = vehicle_from_parameters(values)
    dt_ns = round(values['dt'] * 1e9)
    if abs(dt_ns - values['dt'] * 1e9) > 1e-3:
        raise ValueError(f"dt = {values['dt']!r} s must be a whole number of nanoseconds")
    if 0.0 < values['real_time_factor'] < MIN_REAL_TIME_FACTOR:
        raise ValueError(f"real_time_factor = {values['real_time_factor']!r} must be 0 (as fast "
                         f'as possible) or within [{MIN_REAL_TIME_FACTOR}, 1000]')
    return PlantSettings(vehicle, values['vehicle'], dt_ns * 1e-9, values['duration'],
                         values['real_time_factor'], values['input_timeout'],
                         values['divergence_limit'], values['autostart'],
                         values['road_preview'], values['road_input'],
                         values['road_force_gain'])


DT_RANGE = (1e-5, 0.1)
"""Allowed sample times [s]."""
MIN_REAL_TIME_FACTOR = 0.01
"""Slowest pacing: the plant sleeps between steps inside its loop, so keep those sleeps short."""
NUDGE_AFTER = 0.5  # [s]


class PlantNode(Node):
    """Publishes ``state`` and ``/clock``; advances step k once it has the force and the road
    sample for it; starts episodes on ``start_episode`` and reports them on ``episode_status``."""

    def __init__(self, hot_group):
        super().__init__('plant')
        declare(self, 'vehicle', 'table1', 'vehicle preset', choices=sorted(PRESETS))
        for name in PHYSICAL_FIELDS:
            declare(self, name, -1.0,
                    _PHYSICAL_DESCRIPTIONS[name] + '; negative takes the preset value', -1.0, 1e9)
        declare(self, 'dt', 0.001, 'integration step and sample time [s]', *DT_RANGE)
        declare(self, 'duration', 5.0, 'episode length [s]; 0 runs until stopped', 0.0, 1e6)
        declare(self, 'real_time_factor', 0.0,
                'sim seconds per wall second; 0 runs as fast as possible', 0.0, 1000.0)
        declare(self, 'input_timeout', 5.0,
                'wall time to wait for the force or road sample of a step [s]', 0.01, 3600.0)
        declare(self, 'divergence_limit', 10.0,
                'largest |state| before an episode ends as diverged [m, m/s]', 1e-6, 1e9)
        declare(self, 'autostart', True,
                'start the first episode once a controller and a road are connected',
                read_only=True)
        declare(self, 'road_preview', 32,
                'road samples asked for ahead of the current step (asked again at half)', 1,
                LockstepEpisode.MAX_ROAD_AHEAD)
        declare(self, 'road_input', 'displacement',
                "how the road enters: displacement under the tyre, or force: the paper's "
                'reading, road_force_gain * road as a force on the actuator channel',
                choices=ROAD_INPUTS)
        declare(self, 'road_force_gain', 1.0, 'force per unit road signal with road_input '
                'force [N/unit] (a reference prescale)', -1e12, 1e12)
        self._settings = settings_from(parameter_values(self))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._commit_parameters)

        self._state_layout = topics.state_layout()
        self._road_layout = topics.road_layout()
        self._road_frames = {''}
        self._force_layout = topics.actuator_layout()
        self._state_pub = self.create_publisher(
            topics.JOINT_STATE_TYPE, topics.STATE, STREAM_PUBLISHER_QOS)
        self._clock_pub = self.create_publisher(topics.CLOCK_TYPE, topics.CLOCK, STREAM_QOS)
        self._status_pub = self.create_publisher(String, topics.EPISODE_STATUS,
                                                 STATUS_PUBLISHER_QOS)
        self._road_request_pub = self.create_publisher(String, topics.ROAD_REQUEST, EPISODE_QOS)
        self._force_sub = self.create_subscription(
            topics.JOINT_STATE_TYPE, topics.ACTUATOR_FORCE, self._on_force, STREAM_QOS,
            callback_group=hot_group, raw=True)
        self._road_sub = self.create_subscription(
            topics.JOINT_STATE_TYPE, topics.ROAD_PROFILE, self._on_road, STREAM_QOS,
            callback_group=hot_group, raw=True)
        self.create_subscription(String, topics.START_EPISODE, self._on_start_request,
                                 EPISODE_QOS)
        self.create_subscription(String, topics.STOP_EPISODE, self._on_stop_request,
                                 EPISODE_QOS)
        self.create_timer(0.05, self._supervise)

        self._run = None
        self._run_settings = None
        self._pending = None  # (name, monotonic time requested) of an episode not yet started
        self._states_published = 0
        self._road_requested = -1  # the last road step asked for in this episode
        self._episode_id = ''
        self._next_nudge = 0.0
        self._episode_numbers = itertools.count(1)
        self._autostart_pending = self._settings.autostart
        self._wall_start = 0.0
        self._pace_start = 0.0  # when state 0 went out: the real-time pacing's origin
        self._last_progress = 0.0
        self.get_logger().info(
            f'plant ready: vehicle {self._settings.preset} {self._settings.vehicle}, '
            f'dt {self._settings.dt} s, duration {self._settings.duration} s')

    # parameters
    def _validate_parameters(self, params):
        try:
            settings_from(parameter_values(self, params))
        except ValueError as exc:
            return refuse(str(exc))
        return accept()

    def _commit_parameters(self, params):
        self._settings = settings_from(parameter_values(self))
        self.get_logger().info(
            'parameters changed (' + ', '.join(f'{p.name}={p.value}' for p in params)
            + '); they apply from the next episode')

    # episodes
    def _on_start_request(self, msg):
        self.request_episode(msg.data.strip())

    def _on_stop_request(self, msg):
        name = msg.data.strip()
        if self._run is not None and name in ('', self._run.name):
            self._finish(Outcome.STOPPED, 'stop requested')
        elif self._pending is not None and name in ('', self._pending[0]):
            self._report(EpisodeFinished(self._pending[0], Outcome.STOPPED, 0, 0, 0.0, 0.0,
                                         'stop requested'))
            self._pending = None

    def request_episode(self, name: str = ''):
        """Start an episode as soon as road and controller are connected (ending a running one
        as preempted); if they are not within input_timeout, report it as an input timeout."""
        if self._run is not None:
            self._finish(Outcome.PREEMPTED, f'start of episode {name!r} requested')
        if self._pending is not None:
            self._report(EpisodeFinished(self._pending[0], Outcome.PREEMPTED, 0, 0, 0.0, 0.0,
                                         f'start of episode {name!r} requested'))
        self._autostart_pending = False
        self._pending = (name or f'episode_{next(self._episode_numbers)}', time.monotonic())
        self._start_pending()

    def _start_pending(self):
        name, requested = self._pending
        if not self._peers_connected():
            if time.monotonic() - requested > self._settings.input_timeout:
                self._pending = None
                self._report(EpisodeFinished(
                    name, Outcome.INPUT_TIMEOUT, 0, 0, 0.0, 0.0,
                    f'road and controller not connected within {self._settings.input_timeout} s'))
            return
        self._pending = None
        settings = self._settings
        model = quarter_car(settings.vehicle, settings.road_input, settings.road_force_gain)
        steps = max(1, round(settings.duration / settings.dt)) if settings.duration > 0 else None
        self._run = LockstepEpisode(name, discretize(model, settings.dt), steps,
                                    settings.divergence_limit)
        self._episode_id = uuid.uuid4().hex[:12]
        self._road_layout = topics.road_layout(self._episode_id)
        self._road_frames = {'', self._episode_id}
        self._next_nudge = 0.0
        self._run_settings = settings
        self._states_published = 0
        self._wall_start = self._last_progress = time.monotonic()
        self._clock_pub.publish(encode_time(0))
        self._status_pub.publish(String(data=EpisodeStarted(
            name, settings.dt, settings.duration, self._episode_id).to_json()))
        self._road_requested = -1
        self._request_road(self._run)
        self.get_logger().info(
            f'episode {name!r} started ({steps or "unlimited"} steps)'
            + ('' if settings.road_input == 'displacement' else
               f'; the road is a force input ({settings.road_force_gain:g} N per unit), not a '
               'displacement under the tyre'))

    def _request_road(self, run):
        # Ask for the next road_preview samples once fewer than half of them are left.
        preview = self._run_settings.road_preview
        last = run.steps if run.steps is not None else run.k + preview
        if self._road_requested < last and self._road_requested - run.k < preview // 2 + 1:
            self._road_requested = min(run.k + preview, last)
            self._send_road_request(run)

    def _send_road_request(self, run):
        self._road_request_pub.publish(String(data=RoadRequest(
            self._episode_id, run.dt_ns, self._road_requested).to_json()))

    def _finish(self, outcome: Outcome, reason: str = ''):
        run, self._run = self._run, None
        self._report(EpisodeFinished(run.name, outcome, run.k, self._states_published,
                                     run.stamp_ns() * 1e-9,
                                     time.monotonic() - self._wall_start, reason))

    def _report(self, report: EpisodeFinished):
        self._status_pub.publish(String(data=report.to_json()))
        text = (f'episode {report.episode!r} finished: {report.outcome.value} after '
                f'{report.steps} steps in {report.wall_time:.2f} s'
                + (f' ({report.reason})' if report.reason else ''))
        if report.outcome is Outcome.DONE:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _supervise(self):
        if self._pending is not None:
            self._start_pending()
        elif self._autostart_pending and self._peers_connected():
            self.request_episode()
        run = self._run
        if run is None:
            return
        stalled = time.monotonic() - self._last_progress
        if stalled > self._run_settings.input_timeout:
            missing = ['road sample'] if not run.state_ready else (
                (['actuator force'] if not run.has_force else [])
                + (['road sample'] if not run.has_next_road else []))
            self._finish(Outcome.INPUT_TIMEOUT,
                         f'no {" and ".join(missing)} for step {run.k} within '
                         f'{self._run_settings.input_timeout} s')
        elif run.k == 0 and stalled > NUDGE_AFTER and time.monotonic() > self._next_nudge:
            # A peer whose endpoints we matched before it matched ours can miss the first
            # messages (discovery is not symmetric, and takes seconds here): say them again.
            self._next_nudge = time.monotonic() + NUDGE_AFTER
            self.get_logger().warning(f'no answer to step 0 after {stalled:.1f} s; '
                                      'sending the road request and state 0 again')
            self._send_road_request(run)
            if run.state_ready:
                self._publish_state(run, count=False)

    def _peers_connected(self) -> bool:
        # Matched in both directions, so no message of the first steps is lost to discovery.
        return (self._force_sub.get_publisher_count() >= 1
                and self._road_sub.get_publisher_count() >= 1
                and self._state_pub.get_subscription_count() >= 1
                and self._road_request_pub.get_subscription_count() >= 1)

    # lock-step inputs
    def _reject(self, reason):
        self.get_logger().warning(f'dropped {reason}', throttle_duration_sec=1.0)

    def _on_road(self, data):
        fields, reason = decode_expected(self._road_layout, data, 'road_profile',
                                         self._road_frames)
        if fields is None:
            self._reject(reason)
            return
        run = self._run
        if run is None:
            return
        stamp, (height,), (rate,), _ = fields
        first = not run.state_ready
        reason = run.offer_road(stamp, height, rate)
        if reason:
            self._reject(reason)
        elif first:
            # pace from state 0, not from the start request: a slow handshake (discovery) must
            # not make the paced loop sprint to catch up
            self._last_progress = self._pace_start = time.monotonic()
            self._publish_state(run)
        elif run.step_ready:
            self._advance(run)

    def _on_force(self, data):
        fields, reason = decode_expected(self._force_layout, data, 'actuator_force')
        if fields is None:
            self._reject(reason)
            return
        run = self._run
        if run is None:
            return
        reason = run.offer_force(fields[0], fields[3][0])
        if reason:
            self._reject(reason)
        elif run.step_ready:
            self._advance(run)

    def _advance(self, run):
        factor = self._run_settings.real_time_factor
        if factor > 0.0:
            wait = self._pace_start + run.stamp_ns(run.k + 1) * 1e-9 / factor - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        outcome = run.advance()
        self._last_progress = time.monotonic()
        if outcome is None:
            self._request_road(run)
        if all_finite(run.x):  # a state that overflowed is reported, never published
            self._publish_state(run)
        if outcome is not None:
            self._finish(outcome, 'a state left the divergence limit'
                         if outcome is Outcome.DIVERGED else '')

    def _publish_state(self, run, count=True):
        stamp = run.stamp_ns()
        positions, velocities = run.state_fields()
        self._state_pub.publish(self._state_layout.encode(stamp, positions, velocities))
        self._states_published += count
        # /clock at every step is a second DDS write on the loop's critical path; skip it while
        # no node follows sim time (a late subscriber gets the next step's clock).
        if self._clock_pub.get_subscription_count():
            self._clock_pub.publish(encode_time(stamp))


def main(args=None):
    return run_node(PlantNode, args, poll_sec=CRITICAL_PATH_POLL_SEC)


if __name__ == '__main__':
    raise SystemExit(main())
