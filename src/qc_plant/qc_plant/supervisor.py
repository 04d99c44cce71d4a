"""Episode supervision of the plant, ROS-free: what to do when a message arrives or time passes.

The plant node turns messages into calls (``on_start``, ``on_stop``, ``on_road``, ``on_force``)
and lets time pass (``tick``, and ``on_alarm`` at ``next_alarm()``); every call returns the
actions to take, in order, which the node carries out (publish a state, ask the road for
samples, report an episode). Times are the caller's monotonic clock [s], so the supervisor runs
under a fake clock in tests exactly as in the node.

The rules (contract sections 5-6):

- A start request ends a running (or still pending) episode as preempted. The new episode starts
  as soon as road and controller are connected; if they are not within ``input_timeout``, it
  ends as an input timeout without a step.
- ``autostart`` starts one episode of the plant's own naming once road and controller are
  connected, unless a start request came first.
- An episode asks the road for ``road_preview`` samples ahead and again when half are used.
  State 0 is published when the road sample stamped 0 is in; step k advances once the force for
  state k and the road sample for step k+1 are in. With ``lookahead_time`` (N samples) the road
  of the N steps after k goes out with state k (``lookahead``, with its noise), so state 0
  waits for the samples up to N and step k for the one of step k+N+1; the road is asked N
  samples further ahead.
- With ``real_time_factor`` > 0 a ready step waits until its wall time (counted from state 0):
  the supervisor holds it and says when (``next_alarm``); the caller waits in its spinner, where
  services and stop requests are still answered.
- No progress for ``input_timeout`` ends the episode as an input timeout (a step waiting for its
  wall time is progressing). Until step 0 is answered the road request and state 0 are sent
  again every ``NUDGE_AFTER`` seconds: a peer matched late may have missed them.
- With ``collect_trajectories`` set when an episode of a set duration starts, its states and
  the forces taken for them are kept (``qc_plant.trajectory``) and handed over once its last
  state has its force, or ``LAST_FORCE_WAIT_SEC`` after its end (``TrajectoryDone``). An
  episode of more states than a trajectory may hold (``MAX_TRAJECTORY_ROWS``) keeps none: its
  start (``EpisodeBegan.trajectory_not_kept``) and its end report (``reason``) say so.
"""

from dataclasses import dataclass
import itertools
from typing import Callable
import uuid

from qc_common.episode import (
    EpisodeFinished,
    EpisodeStarted,
    Outcome,
    RoadRequest,
    episode_name_error,
)
from qc_model.damped_step import make_step
from qc_model.model import quarter_car
from qc_plant.lockstep import LockstepEpisode
from qc_plant.plant_settings import PlantSettings
from qc_plant.sensors import SensorNoise, measured
from qc_plant.shown_lookahead import ShownLookahead
from qc_plant.trajectory import LAST_FORCE_WAIT_SEC, EpisodeTrajectory, trajectory_not_kept

__all__ = ['Dropped', 'EpisodeBegan', 'EpisodeEnded', 'EpisodeSupervisor', 'NUDGE_AFTER',
           'PublishLookahead', 'PublishState', 'RequestRoad', 'Resending', 'TrajectoryDone']

NUDGE_AFTER = 0.5
"""Wall time without an answer to step 0 after which it is sent again [s]."""


@dataclass(slots=True)  # one per step: a frozen dataclass is eight times slower to make
class PublishState:
    """Publish ``state`` (and ``/clock``, ``sensors``, ``actuator_applied``) for the step
    stamped ``stamp_ns``. ``new`` is False for a state sent again. ``read_sensors()``: what
    the sensors read at t_k (computed when asked: only a reader of ``sensors`` needs it);
    ``applied_force``: the force applied just before t_k [N]. Read-only, as every action."""

    stamp_ns: int
    positions: tuple
    velocities: tuple
    new: bool = True
    read_sensors: Callable[[], tuple] = None
    applied_force: float = 0.0
    lookahead: tuple = None  # (heights, rates) arrays of steps k+1..k+N [m, m/s]; None: off


@dataclass(slots=True)
class PublishLookahead:
    """Publish ``road_lookahead`` of the step stamped ``stamp_ns`` ahead of its state:
    ``(heights, rates)``, arrays of the N steps after it [m, m/s]."""

    stamp_ns: int
    lookahead: tuple


@dataclass(frozen=True)
class RequestRoad:
    """Publish ``request`` on ``road_request``."""

    request: RoadRequest


@dataclass(frozen=True)
class EpisodeBegan:
    """Publish the start report (and ``/clock`` at 0); the episode runs with ``settings``.
    ``trajectory_not_kept``: why it keeps no trajectory though one is read (a warning), or
    ''."""

    started: EpisodeStarted
    settings: PlantSettings
    trajectory_not_kept: str = ''


@dataclass(frozen=True)
class EpisodeEnded:
    """Publish the end report."""

    report: EpisodeFinished


@dataclass(frozen=True)
class TrajectoryDone:
    """Publish ``trajectory`` (an ended episode's ``EpisodeTrajectory``)."""

    trajectory: EpisodeTrajectory


@dataclass(frozen=True)
class Dropped:
    """An input was refused: say why (throttled); nothing else changed."""

    reason: str


@dataclass(frozen=True)
class Resending:
    """Step 0 had no answer for ``stalled_sec``: the road request (and state 0) go again."""

    stalled_sec: float


class EpisodeSupervisor:
    """Runs the plant's episodes one at a time.

    Parameters
    ----------
    settings : PlantSettings
        The settings the next episode starts with (``settings`` may be replaced at any time;
        a running episode keeps its own).
    new_episode_id : callable, optional
        Returns a fresh episode id (default: 12 random hex digits).
    """

    def __init__(self, settings: PlantSettings, new_episode_id=None):
        self.settings = settings
        self._new_id = new_episode_id or (lambda: uuid.uuid4().hex[:12])
        self._numbers = itertools.count(1)
        self._autostart = settings.autostart
        self._pending = None       # (name, requested at) of an episode not yet started
        self.run = None            # the LockstepEpisode running, if any
        self.run_settings = None
        self.episode_id = ''
        self._states_published = 0
        self._road_requested = -1  # the last road step asked for
        self._ended_last_stamp_ns = None  # the last state stamp of the episode that ended last
        self._wall_start = self._pace_start = self._last_progress = self._next_nudge = 0.0
        self._paced_due = None     # wall time at which a held (ready) step may advance
        self._noise = None         # the running episode's SensorNoise
        self._lookahead = ShownLookahead()  # what it shows of the road ahead
        self._sensor_error = None  # the noise of the last new state's sensors
        self.collect_trajectories = False  # read when an episode starts
        self._trajectory = None    # the running episode's EpisodeTrajectory, if kept
        self._trajectory_not_kept = ''  # why the running episode keeps none though it is read
        self._closing = None       # an ended episode's, waiting for its last force

    # requests
    def on_start(self, name: str, now: float, peers_connected: bool) -> list:
        """A start request (empty ``name``: the plant names the episode)."""
        refused = episode_name_error(name)
        if refused:  # dropped before anything changes: the episode running goes on
            return [Dropped(f'start request: {refused}')]
        actions = self._preempt(f'start of episode {name!r} requested', now)
        self._autostart = False
        self._pending = (name or f'episode_{next(self._numbers)}', now)
        return actions + self._start_pending(now, peers_connected)

    def on_stop(self, name: str, now: float) -> list:
        """A stop request for episode ``name`` (empty: whichever runs or waits)."""
        if self.run is not None and name in ('', self.run.name):
            return self._finish(Outcome.STOPPED, 'stop requested', now)
        if self._pending is not None and name in ('', self._pending[0]):
            pending, self._pending = self._pending, None
            return [EpisodeEnded(_not_started(pending[0], Outcome.STOPPED, 'stop requested'))]
        return []

    # lock-step inputs
    def on_road(self, stamp_ns: int, height: float, rate: float, now: float) -> list:
        """A road sample (already checked to be well formed and of this episode)."""
        run = self.run
        if run is None:
            return []
        first = not run.state_ready
        reason = run.offer_road(stamp_ns, height, rate)
        if reason:
            return [Dropped(reason)]
        if first:
            if not run.state_ready:  # state 0 waits for its look-ahead
                return []
            # pace from state 0, not from the start request: a slow handshake (discovery) must
            # not make the paced loop sprint to catch up
            self._last_progress = self._pace_start = now
            return [self._state(run)]
        return self._advance_if_ready(run, now)

    def on_force(self, stamp_ns: int, force: float, now: float) -> list:
        """An actuator force (already checked to be well formed)."""
        run = self.run
        if run is None:
            closing = self._closing
            if closing is not None and stamp_ns == closing.last_stamp_ns:
                closing.add_force(force)
                return self._hand_over()
            return []
        reason = run.offer_force(stamp_ns, force)
        if reason:
            if stamp_ns == self._ended_last_stamp_ns:  # the ended episode's last answer, late
                self._ended_last_stamp_ns = None
                return []
            return [Dropped(reason)]
        if self._trajectory is not None:
            self._trajectory.add_force(force)
        return self._advance_if_ready(run, now)

    # time
    def tick(self, now: float, peers_connected: bool) -> list:
        """Let time pass: start what waits for peers, time out, resend step 0."""
        if self._closing is not None and now - self._closing.ended_at > LAST_FORCE_WAIT_SEC:
            return self._hand_over() + self.tick(now, peers_connected)
        if self._pending is not None:
            return self._start_pending(now, peers_connected)
        if self._autostart and peers_connected:
            return self.on_start('', now, peers_connected)
        run = self.run
        if run is None or self._paced_due is not None:
            return self.on_alarm(now) if self._paced_due is not None else []
        stalled = now - self._last_progress
        timeout = self.run_settings.input_timeout
        if stalled > timeout:
            missing = ['road sample'] if not run.state_ready else (
                (['actuator force'] if not run.has_force else [])
                + (['road sample'] if not run.has_next_road else []))
            return self._finish(Outcome.INPUT_TIMEOUT, f'no {" and ".join(missing)} for step '
                                f'{run.k} within {timeout:g} s', now)
        if run.k == 0 and stalled > NUDGE_AFTER and now > self._next_nudge:
            self._next_nudge = now + NUDGE_AFTER
            actions = [Resending(stalled), self._road_request(run)]
            if run.state_ready:
                actions.append(self._state(run, new=False))
            return actions
        return []

    def next_alarm(self):
        """Wall time at which a held step is due (call ``on_alarm`` then), or None."""
        return self._paced_due

    def on_alarm(self, now: float) -> list:
        """Advance the held step if its wall time has come."""
        run = self.run
        if self._paced_due is None or run is None or now < self._paced_due:
            return []
        return self._advance(run, now)

    # internals
    def _preempt(self, reason, now):
        actions = []
        if self.run is not None:
            actions += self._finish(Outcome.PREEMPTED, reason, now)
        if self._pending is not None:
            actions.append(EpisodeEnded(_not_started(self._pending[0], Outcome.PREEMPTED,
                                                     reason)))
            self._pending = None
        return actions

    def _start_pending(self, now, peers_connected):
        name, requested = self._pending
        settings = self.settings
        if not peers_connected:
            if now - requested > settings.input_timeout:
                self._pending = None
                return [EpisodeEnded(_not_started(
                    name, Outcome.INPUT_TIMEOUT,
                    f'road and controller not connected within {settings.input_timeout:g} s'))]
            return []
        self._pending = None
        model = quarter_car(settings.vehicle, settings.road_input, settings.road_force_gain)
        stepper = make_step(model, settings.vehicle, settings.dt, settings.options,
                            road_under_tire=settings.road_input == 'displacement')
        self.run = LockstepEpisode(name, stepper, settings.steps, settings.divergence_limit,
                                   settings.lookahead_steps)
        self._noise = SensorNoise(settings.noise_std, settings.noise_bias, settings.noise_seed)
        self._lookahead = ShownLookahead(settings.lookahead_noise_std,
                                         settings.lookahead_noise_seed)
        self._sensor_error = None
        self.run_settings = settings
        self.episode_id = self._new_id()
        self._states_published = 0
        self._road_requested = -1
        self._paced_due = None
        self._next_nudge = 0.0
        self._wall_start = self._last_progress = now
        actions = self._hand_over()  # the episode before's, without its last force
        self._trajectory, self._trajectory_not_kept = self._new_trajectory(name, settings.steps)
        began = EpisodeBegan(EpisodeStarted(name, settings.dt, settings.duration,
                                            self.episode_id, car=settings.announced_car()),
                             settings, self._trajectory_not_kept)
        return actions + [began] + self._request_road(self.run)

    def _new_trajectory(self, name, steps):
        """The trajectory an episode of ``steps`` keeps (None: not read, unlimited or too
        long) and why a read one is not kept ('' if it is)."""
        if not self.collect_trajectories or steps is None:
            return None, ''
        too_long = trajectory_not_kept(steps)
        return (None, too_long) if too_long else (EpisodeTrajectory(name, steps + 1), '')

    def _request_road(self, run):
        # Ask for the next road_preview samples (beyond the look-ahead) once fewer than half
        # of them are left.
        preview, ahead = self.run_settings.road_preview, run.lookahead_steps
        last = run.steps + ahead if run.steps is not None else run.k + ahead + preview
        if self._road_requested < last and \
                self._road_requested - run.k < ahead + preview // 2 + 1:
            self._road_requested = min(run.k + ahead + preview, last)
            return [self._road_request(run)]
        return []

    def _road_request(self, run):
        return RequestRoad(RoadRequest(self.episode_id, run.dt_ns, self._road_requested))

    def _advance_if_ready(self, run, now):
        if not run.step_ready:
            return []
        factor = self.run_settings.real_time_factor
        if factor > 0.0:
            due = self._pace_start + run.stamp_ns(run.k + 1) * 1e-9 / factor
            if now < due:
                self._paced_due = due
                return []
        return self._advance(run, now)

    def _advance(self, run, now):
        self._paced_due = None
        outcome = run.advance()
        self._last_progress = now
        actions = self._request_road(run) if outcome is None else []
        if run.state_is_finite():  # a state that overflowed is reported, never published
            actions.append(self._state(run))
            early = self._lookahead.early(run) if outcome is None and run.lookahead_steps \
                else None
            if early is not None:
                actions.append(PublishLookahead(*early))
        if outcome is not None:
            actions += self._finish(outcome, 'a state left the divergence limit'
                                    if outcome is Outcome.DIVERGED else '', now)
        return actions

    def _state(self, run, new=True):
        positions, velocities = run.state_fields()
        self._states_published += new
        if new:  # a resent state reads the same, not new noise
            self._sensor_error = self._noise.error()
            if self._trajectory is not None:
                self._trajectory.add_state(run.stamp_ns(), positions, velocities)
        error, read_true = self._sensor_error, run.sensor_reader()
        return PublishState(run.stamp_ns(), positions, velocities, new,
                            lambda: measured(read_true(), error), run.applied_force,
                            self._lookahead.with_state(run, new))

    def _finish(self, outcome, reason, now):
        run, self.run = self.run, None
        self._ended_last_stamp_ns = run.stamp_ns()
        self._paced_due = None
        if self._trajectory_not_kept:  # the report says so too: a reader waits for none
            reason = f'{reason}; {self._trajectory_not_kept}' if reason \
                else self._trajectory_not_kept
            self._trajectory_not_kept = ''
        ended = [EpisodeEnded(EpisodeFinished(run.name, outcome, run.k, self._states_published,
                                              run.stamp_ns() * 1e-9, now - self._wall_start,
                                              reason, run.time_airborne, self.episode_id))]
        self._closing, self._trajectory = self._trajectory, None
        if self._closing is None:
            return ended
        self._closing.ended_at = now
        return ended + (self._hand_over() if self._closing.complete else [])

    def _hand_over(self):
        """The ended episode's trajectory, as it is now, to publish."""
        closing, self._closing = self._closing, None
        return [] if closing is None else [TrajectoryDone(closing)]


def _not_started(name, outcome, reason):
    return EpisodeFinished(name, outcome, 0, 0, 0.0, 0.0, reason)
