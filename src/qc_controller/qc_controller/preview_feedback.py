"""The side of the lock-step of the laws that design for the plant's car (``preview_lq``,
``mpc``, and the semi-active damper's ``add`` and ``sh_add``), ROS-free: each step's ``state``,
its ``road_lookahead`` (with a look-ahead), ``actuator_applied`` (with a lag) and ``sensors``
(for a law that reads them) paired by stamp and answered with the preview LQ
(``qc_controller.preview_lq``), the MPC (``qc_controller.mpc``) or the switching damper
(``qc_controller.damper_laws``) designed for the car the plant announced in the episode's start
report (``qc_common.episode.EpisodeStarted.car``).

A design is made when an episode starts on a car, sample time or look-ahead not designed for
yet, or after ``ride_weights`` change, and kept while they stay; what it was designed for is
logged. When the plant reports the episode's end, ``on_finished`` gives the law's own report of
it (``qc_common.episode.LawReport``: the steps answered, those the MPC left to the preview LQ).
Until a start report is seen there is no design: the step waits for it (the report and state 0
travel on different topics).
"""

from dataclasses import dataclass

from qc_common.episode import LawReport
from qc_controller.damper_laws import DAMPER_LAWS, DEFAULT_SH_ADD_CROSSOVER, DamperLaw
from qc_controller.preview_lq import check_ride_weights, design_preview_lq
from qc_model.semi_active import DEFAULT_DAMPING_RANGE
from qc_model.vehicle import VehicleParameters

__all__ = ['DEFAULT_RIDE_WEIGHTS', 'LawSettings', 'PreviewFeedback']

DEFAULT_MPC_HORIZON, DEFAULT_MPC_TRAVEL_LIMIT = 50, 0.15
"""The MPC's horizon [steps] (0.2 s at the tuner's 4 ms) and travel limit [m]."""
DEFAULT_RIDE_WEIGHTS = (1.0e4, 1.0e5, 1.0e-5)
"""[w_travel 1/s^4, w_tyre 1/s^4, w_force (m/s^2)^2/N^2]: a comfort-leaning start."""
_PENDING_KEPT = 64
"""Steps held at most while their other parts are awaited (older ones are dropped)."""


@dataclass(frozen=True)
class LawSettings:
    """Which law designs from the announced car: ``preview_lq``, or ``mpc`` over ``horizon``
    steps within ``travel_limit`` [m] (0: none) and the car's force limit and tyre."""

    name: str = 'preview_lq'
    horizon: int = DEFAULT_MPC_HORIZON
    travel_limit: float = DEFAULT_MPC_TRAVEL_LIMIT
    time_limit: float = 0.0  # the longest a solve may take [s]; 0: none
    crossover: float = DEFAULT_SH_ADD_CROSSOVER  # sh_add's [Hz]

    def design(self, car: dict, dt: float, ride_weights):
        if self.name in DAMPER_LAWS:  # the car's damper range (an older plant's: the default)
            return DamperLaw(self.name, car.get('damping_range', DEFAULT_DAMPING_RANGE),
                             self.crossover)
        vehicle, steps = VehicleParameters(**car['vehicle']), int(car['lookahead_steps'])
        lag = float(car['actuator_time_constant'])
        if self.name != 'mpc':
            return design_preview_lq(vehicle, dt, ride_weights, steps, lag)
        from qc_controller.mpc import MpcLaw, MpcLimits

        limits = MpcLimits(float(car['force_limit']), self.travel_limit,
                           bool(car['tire_lift_off']))
        return MpcLaw(vehicle, dt, ride_weights, self.horizon, steps, lag, limits,
                      self.time_limit)

    def describe(self) -> str:
        if self.name == 'sh_add':
            return f', crossover {self.crossover:g} Hz'
        return '' if self.name != 'mpc' else (
            f', horizon {self.horizon} steps, travel limit {self.travel_limit:g} m'
            + (f', solves within {self.time_limit:g} s' if self.time_limit > 0 else ''))


class PreviewFeedback:
    """Pairs a step's inputs and gives its force; ``log(text)`` and ``error(text)`` report."""

    def __init__(self, log=print, error=print):
        self._log, self._error = log, error
        self.ride_weights = DEFAULT_RIDE_WEIGHTS
        self.law = LawSettings()
        self.design = None          # the PreviewLQ or MpcLaw in use (None: answer 0 N)
        self._designed_for = None   # what ``design`` was made for
        self._started = None        # the last start report's (car, dt)
        self._seen_start = False    # any start report
        self._fresh = False         # a start report came since the last state 0 answered
        self._last_stamp = None     # of the last step answered [ns]
        self._pending = {}          # stamp -> {'state': .., 'lookahead': .., 'applied': ..}
        self._episode = None        # the start report of the episode being answered
        self._answered = self._fallbacks = 0  # its steps, and those the MPC fell back on

    def reset(self) -> None:
        """Forget the steps and episodes seen (the law is switched on again)."""
        self._seen_start = self._fresh = False
        self._last_stamp, self._pending = None, {}

    def configure(self, ride_weights, law: 'LawSettings' = None) -> None:
        """New weights (ValueError naming bad ones) and law: from now if an episode's car is
        known."""
        self.ride_weights = check_ride_weights(ride_weights)
        self.law = law or LawSettings()
        if self._started is not None:
            self._redesign(*self._started)

    def on_started(self, started) -> list:
        """An ``EpisodeStarted``: design for its car; returns ``[(stamp, force)]`` of the
        steps that waited for it. A report without a car is an older plant's: nothing to
        design from, and the answer is 0 N."""
        self._seen_start = self._fresh = True
        self._episode, self._answered, self._fallbacks = started, 0, 0
        if started.car is None:
            self._error(f'episode {started.episode!r}: the plant announces no car; '
                        'preview_lq cannot design, answering 0 N')
            self._started, self.design, self._designed_for = None, None, None
        else:
            self._started = (started.car, started.dt)
            self._redesign(started.car, started.dt)
        # the steps waiting are this episode's (a report may come after its first steps, on
        # another topic); a step's parts come again each episode and replace any left over
        answered = []
        for stamp in sorted(self._pending):
            parts = self._pending.get(stamp, {})
            force = self.take(stamp, 'state', parts['state']) if 'state' in parts else None
            if force is not None:
                answered.append((stamp, force))
        return answered

    def on_finished(self, finished):
        """The plant's end report of an episode: the law's ``LawReport`` of it (once), or None
        if it is not the episode answered."""
        started = self._episode
        if started is None or finished.episode != started.episode:
            return None
        self._episode = None
        report = LawReport(started.episode, started.episode_id, self.law.name, self._answered,
                           self._fallbacks)
        if report.fallbacks:
            self._error(f'mpc: {report.fallbacks} of {report.steps} steps of episode '
                        f'{report.episode!r} took the preview LQ (a solve that failed or was '
                        'late)')
        return report

    def _redesign(self, car, dt) -> None:
        key = (repr(sorted(car.get('vehicle', {}).items())), car.get('actuator_time_constant'),
               car.get('lookahead_steps'), car.get('force_limit'), car.get('tire_lift_off'), dt,
               repr(car.get('damping_range')), self.ride_weights, self.law)
        if key == self._designed_for:
            return
        name = self.law.name
        try:
            self.design = self.law.design(car, dt, self.ride_weights)
        except (TypeError, KeyError, ValueError) as exc:
            self.design, self._designed_for = None, key
            self._error(f'{name}: no design for the announced car ({exc}); answering 0 N')
            return
        self._designed_for = key
        if isinstance(self.design, DamperLaw):
            self._log(f'{self.design.describe()}, for dt {dt:g} s')
            return
        feedback = getattr(self.design, 'fallback', self.design).feedback
        self._log(f'{name} designed for dt {dt:g} s, {car["lookahead_steps"]} road samples '
                  f'ahead, actuator lag {car["actuator_time_constant"]:g} s, ride_weights '
                  f'{list(self.ride_weights)}{self.law.describe()}, car {car["vehicle"]}: K = '
                  f'{[round(float(k), 3) for k in feedback]}')

    def needs(self) -> tuple:
        """The parts a step needs besides its state, with the design in use."""
        design = self.design
        if design is None:
            return ()
        return (('lookahead',) if design.lookahead_steps else ()) + (
            ('applied',) if design.lag_time_constant > 0 else ()) + (
            ('sensors',) if getattr(design, 'reads_sensors', False) else ())

    def take(self, stamp: int, part: str, value):
        """One part of step ``stamp`` (``state``: (positions, velocities) as on ``state``;
        ``lookahead``: the heights; ``applied``: the force [N]; ``sensors``: the body
        acceleration [m/s^2]); returns the step's force [N] once it is whole, else None."""
        parts = self._pending.setdefault(stamp, {})
        parts[part] = value
        if len(self._pending) > _PENDING_KEPT:
            self._pending.pop(next(iter(self._pending)))
        if 'state' not in parts or any(need not in parts for need in self.needs()):
            return None
        if not self._seen_start:
            return None  # no start report yet: nothing to design from
        # a new episode's state 0 waits for its start report (another topic, another car)
        if stamp == 0 and self._last_stamp not in (None, 0) and not self._fresh:
            return None
        del self._pending[stamp]
        self._last_stamp = stamp
        if stamp == 0:
            self._fresh = False
        self._answered += 1
        design = self.design
        if design is None:
            return 0.0
        (z1, z2, road_now), (z1_rate, z2_rate, _) = parts['state']
        before = getattr(design, 'fallbacks', 0)
        sensed = {'body_acceleration': parts['sensors']} if 'sensors' in parts else {}
        force = design.force((z1, z1_rate, z2, z2_rate), road_now, parts.get('lookahead', ()),
                             parts.get('applied', 0.0), **sensed)
        self._fallbacks += getattr(design, 'fallbacks', 0) - before
        return force
