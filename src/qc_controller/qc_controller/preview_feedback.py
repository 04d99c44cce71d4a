"""The ``preview_lq`` law's side of the lock-step, ROS-free: each step's ``state``, its
``road_lookahead`` (with a look-ahead) and ``actuator_applied`` (with a lag) paired by stamp and
answered with the preview LQ (``qc_controller.preview_lq``) designed for the car the plant
announced in the episode's start report (``qc_common.episode.EpisodeStarted.car``).

A design is made when an episode starts on a car, sample time or look-ahead not designed for
yet, or after ``ride_weights`` change, and kept while they stay; what it was designed for is
logged. Until a start report is seen there is no design: the step waits for it (the report and
state 0 travel on different topics).
"""

from qc_controller.preview_lq import check_ride_weights, design_preview_lq
from qc_model.vehicle import VehicleParameters

__all__ = ['DEFAULT_RIDE_WEIGHTS', 'PreviewFeedback']

DEFAULT_RIDE_WEIGHTS = (1.0e4, 1.0e5, 1.0e-5)
"""[w_travel 1/s^4, w_tyre 1/s^4, w_force (m/s^2)^2/N^2]: a comfort-leaning start."""
_PENDING_KEPT = 64
"""Steps held at most while their other parts are awaited (older ones are dropped)."""


class PreviewFeedback:
    """Pairs a step's inputs and gives its force; ``log(text)`` and ``error(text)`` report."""

    def __init__(self, log=print, error=print):
        self._log, self._error = log, error
        self.ride_weights = DEFAULT_RIDE_WEIGHTS
        self.design = None          # the PreviewLQ in use (None: answer 0 N)
        self._designed_for = None   # what ``design`` was made for
        self._started = None        # the last start report's (car, dt)
        self._seen_start = False    # any start report
        self._fresh = False         # a start report came since the last state 0 answered
        self._last_stamp = None     # of the last step answered [ns]
        self._pending = {}          # stamp -> {'state': .., 'lookahead': .., 'applied': ..}

    def configure(self, ride_weights) -> None:
        """New weights (ValueError naming bad ones): from now if an episode's car is known."""
        self.ride_weights = check_ride_weights(ride_weights)
        if self._started is not None:
            self._redesign(*self._started)

    def on_started(self, started) -> list:
        """An ``EpisodeStarted``: design for its car; returns ``[(stamp, force)]`` of the
        steps that waited for it. A report without a car is an older plant's: nothing to
        design from, and the answer is 0 N."""
        self._seen_start = self._fresh = True
        if started.car is None:
            self._error(f'episode {started.episode!r}: the plant announces no car; '
                        'preview_lq cannot design, answering 0 N')
            self._started, self.design, self._designed_for = None, None, None
        else:
            self._started = (started.car, started.dt)
            self._redesign(started.car, started.dt)
        if self._last_stamp is not None:  # what is left of the episode before is stale
            self._pending = {0: self._pending[0]} if 0 in self._pending else {}
        answered = []
        for stamp in sorted(self._pending):
            parts = self._pending.get(stamp, {})
            force = self.take(stamp, 'state', parts['state']) if 'state' in parts else None
            if force is not None:
                answered.append((stamp, force))
        return answered

    def _redesign(self, car, dt) -> None:
        key = (repr(sorted(car.get('vehicle', {}).items())), car.get('actuator_time_constant'),
               car.get('lookahead_steps'), dt, self.ride_weights)
        if key == self._designed_for:
            return
        try:
            self.design = design_preview_lq(
                VehicleParameters(**car['vehicle']), dt, self.ride_weights,
                int(car['lookahead_steps']), float(car['actuator_time_constant']))
        except (TypeError, KeyError, ValueError) as exc:
            self.design, self._designed_for = None, key
            self._error(f'preview_lq: no design for the announced car ({exc}); answering 0 N')
            return
        self._designed_for = key
        self._log(f'preview_lq designed for dt {dt:g} s, {car["lookahead_steps"]} road samples '
                  f'ahead, actuator lag {car["actuator_time_constant"]:g} s, ride_weights '
                  f'{list(self.ride_weights)}, car {car["vehicle"]}: K = '
                  f'{[round(float(k), 3) for k in self.design.feedback]}')

    def needs(self) -> tuple:
        """The parts a step needs besides its state, with the design in use."""
        design = self.design
        if design is None:
            return ()
        return (('lookahead',) if design.lookahead_steps else ()) + (
            ('applied',) if design.lag_time_constant > 0 else ())

    def take(self, stamp: int, part: str, value):
        """One part of step ``stamp`` (``state``: (positions, velocities) as on ``state``;
        ``lookahead``: the heights; ``applied``: the force [N]); returns the step's force [N]
        once it is whole, else None."""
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
        if self.design is None:
            return 0.0
        (z1, z2, road_now), (z1_rate, z2_rate, _) = parts['state']
        return self.design.force((z1, z1_rate, z2, z2_rate), road_now,
                                 parts.get('lookahead', ()), parts.get('applied', 0.0))
