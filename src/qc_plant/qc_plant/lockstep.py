"""One episode of the lock-step simulation, as a ROS-free state machine (contract sections 5-6).

Step k (sim time ``t_k = k dt``) advances only when both inputs for it are in: the controller's
force stamped ``t_k`` and the road sample stamped ``t_{k+1}`` (the road's height at the step's
far end; the road is linear in between). The road sample stamped 0 comes first and completes
state 0. The road may send its samples ahead of the plant (it previews the road), in order; they
wait in a bounded queue. With a look-ahead of N samples, state k is complete only with the road
of steps k+1..k+N in as well (it is shown with the state, ``lookahead``), so step k waits for
the sample of step k+N+1. The plant node feeds messages in and publishes what this returns.
"""

import math

import numpy as np

from qc_common.episode import Outcome
from qc_model.exact_step import ExactStep

__all__ = ['LockstepEpisode', 'RoadAhead']


class RoadAhead:
    """The road samples in, not yet reached, ``(zr_j, zr'_j)`` for j = k+1, k+2, ...: a ring of
    at most ``capacity``, each sample written twice (at i and i + capacity) so that a
    look-ahead of them is one slice, not a walk or an index array per step."""

    def __init__(self, capacity: int):
        self._capacity = max(int(capacity), 1)
        self._ring = np.zeros((2, 2 * self._capacity))
        self._first = self._size = 0

    def __len__(self) -> int:
        return self._size

    def append(self, height: float, rate: float) -> None:
        capacity = self._capacity
        if self._size == capacity:
            raise IndexError(f'the road ahead holds {capacity} samples at most')
        at = (self._first + self._size) % capacity
        self._ring[:, at] = self._ring[:, at + capacity] = height, rate
        self._size += 1

    def popleft(self) -> tuple:
        height, rate = self._ring[:, self._first]
        self._first = (self._first + 1) % self._capacity
        self._size -= 1
        return float(height), float(rate)

    def window(self, start: int, count: int):
        """``(heights, rates)``: a view of the ``count`` samples from the ``start``-th on (at
        most the samples held); copy it to keep it past the next ``append``."""
        if start < 0 or count < 0 or start + count > self._size:
            raise IndexError(f'samples {start}..{start + count} of {self._size} held')
        return self._ring[:, self._first + start:self._first + start + count]


class LockstepEpisode:
    """Integrate one episode from rest at static equilibrium.

    Parameters
    ----------
    name : str
        Episode name, reported back in the status messages.
    stepper : ExactStep
        The exact step (with the actuator and tyre options); its ``dt`` [s] is the sample
        time.
    steps : int or None
        Number of steps to run; None runs until stopped.
    divergence_limit : float
        Largest allowed ``|x_i|`` [m, m/s]; beyond it the episode ends as diverged.
    lookahead_steps : int
        N, the road samples beyond step k that complete state k (0: none).
    """

    MAX_ROAD_AHEAD = 1024
    """Road samples held beyond the current step at most (a bound on a runaway publisher)."""

    def __init__(self, name: str, stepper: ExactStep, steps, divergence_limit,
                 lookahead_steps: int = 0):
        self.name = name
        self.stepper = stepper
        self.dt_ns = round(stepper.dt * 1e9)
        self.steps = steps
        self.divergence_limit = float(divergence_limit)
        self.lookahead_steps = int(lookahead_steps)
        self.k = 0
        self.x = np.zeros(4)
        self.road = None           # (zr_k, zr'_k) once state k is complete
        self._road_ahead = RoadAhead(self.MAX_ROAD_AHEAD + self.lookahead_steps)
        self._force = None         # u_k
        self.applied_force = 0.0   # the force applied just before t_k (the lag's state) [N]
        self.damping = None        # the semi-active damper's c_{k-1} (None: none yet) [N s/m]
        self.accelerations = None  # (z1'', z2'') just before t_k [m/s^2], None: ideal, not
        self._last_inputs = (0.0, 0.0)  # yet computed; (force, road rate) of the step ended
        self.time_airborne = 0.0   # in the episode so far [s]

    def stamp_ns(self, k=None) -> int:
        """Sim time of step ``k`` (default: the current one) [ns]."""
        return (self.k if k is None else k) * self.dt_ns

    @property
    def state_ready(self) -> bool:
        """True once state k (x, the road under the wheel and its look-ahead) is known."""
        return self.road is not None and len(self._road_ahead) >= self.lookahead_steps

    def lookahead(self, later: int = 0):
        """``(heights, rates)`` of the road at steps k+1 .. k+N [m, m/s] (state k's), or of
        state k+``later``'s (None while its road is not all in)."""
        if len(self._road_ahead) < self.lookahead_steps + later:
            return None
        heights, rates = self._road_ahead.window(later, self.lookahead_steps)
        return heights, rates

    def expected_road_stamp(self) -> int:
        if self.road is None:
            return 0
        return self.stamp_ns(self.k + 1 + len(self._road_ahead))

    def offer_road(self, stamp_ns: int, height: float, rate: float) -> str:
        """Take the next road sample (samples come in order); return '' if accepted, else why
        it was not."""
        expected = self.expected_road_stamp()
        if stamp_ns != expected:
            return f'road sample stamped {stamp_ns} ns, expected {expected} ns'
        if self.road is None:
            self.road = (height, rate)
        elif len(self._road_ahead) >= self.MAX_ROAD_AHEAD + self.lookahead_steps:
            return (f'road sample stamped {stamp_ns} ns is more than '
                    f'{self.MAX_ROAD_AHEAD + self.lookahead_steps} ahead')
        else:
            self._road_ahead.append(height, rate)
        return ''

    def offer_force(self, stamp_ns: int, force: float) -> str:
        """Take the actuator force; return '' if accepted, else why it was not."""
        expected = self.stamp_ns()
        if self.road is None or stamp_ns != expected:
            return f'actuator force stamped {stamp_ns} ns, expected {expected} ns'
        self._force = force
        return ''

    @property
    def has_force(self) -> bool:
        return self._force is not None

    @property
    def has_next_road(self) -> bool:
        """Whether the road of step k+1 (and its look-ahead, k+2..k+N+1) is in."""
        return len(self._road_ahead) > self.lookahead_steps

    @property
    def step_ready(self) -> bool:
        return self._force is not None and self.has_next_road

    def advance(self):
        """Integrate step k to k+1; return the Outcome if the episode ended, else None."""
        next_road = self._road_ahead.popleft()
        result = self.stepper.step(self.x, self.applied_force, self._force, self.road[0],
                                   next_road[0], self.damping)
        self.x, self.applied_force = result.state, result.applied_force
        self.damping = result.damping
        self.accelerations = result.accelerations
        self._last_inputs = (result.applied_force,
                             (next_road[0] - self.road[0]) / self.stepper.dt)
        self.time_airborne += result.time_airborne
        self.k += 1
        self.road, self._force = next_road, None
        if not all(math.isfinite(v) and abs(v) <= self.divergence_limit for v in self.x):
            return Outcome.DIVERGED
        if self.steps is not None and self.k >= self.steps:
            return Outcome.DONE
        return None

    def state_is_finite(self) -> bool:
        """False once a state overflowed (it is reported, never published)."""
        return all(math.isfinite(v) for v in self.x)

    def sensor_reader(self):
        """A function giving the true ``(body_acceleration, wheel_acceleration,
        suspension_deflection)`` of step k [m/s^2, m/s^2, m] whenever it is called:
        accelerations just before t_k (the step that ended), deflection z1 - z2 at t_k. The
        ideal car's accelerations are only computed if asked for (most steps nobody reads
        them)."""
        x, accelerations, road_height = self.x, self.accelerations, self.road[0]
        force, road_rate = self._last_inputs
        stepper = self.stepper

        def read():
            body, wheel = accelerations or stepper.ideal_accelerations(x, force, road_height,
                                                                       road_rate)
            return body, wheel, float(x[0] - x[2])
        return read

    def state_fields(self):
        """(positions, velocities) of the ``state`` message for step k."""
        z1, z1_rate, z2, z2_rate = self.x.tolist()
        height, rate = self.road
        return (z1, z2, height), (z1_rate, z2_rate, rate)
