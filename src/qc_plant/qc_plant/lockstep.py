"""One episode of the lock-step simulation, as a ROS-free state machine (contract sections 5-6).

Step k (sim time ``t_k = k dt``) advances only when both inputs for it are in: the controller's
force stamped ``t_k`` and the road sample stamped ``t_{k+1}`` (the road's height at the step's
far end; the road is linear in between). The road sample stamped 0 comes first and completes
state 0. The plant node feeds messages in and publishes what this returns.
"""

import math

import numpy as np

from qc_common.episode import Outcome
from qc_plant.discretize import Discretization

__all__ = ['LockstepEpisode']


class LockstepEpisode:
    """Integrate one episode from rest at static equilibrium.

    Parameters
    ----------
    name : str
        Episode name, reported back in the status messages.
    discretization : Discretization
        The exact step; its ``dt`` [s] is the sample time.
    steps : int or None
        Number of steps to run; None runs until stopped.
    divergence_limit : float
        Largest allowed ``|x_i|`` [m, m/s]; beyond it the episode ends as diverged.
    """

    def __init__(self, name: str, discretization: Discretization, steps, divergence_limit):
        self.name = name
        self.discretization = discretization
        self.dt_ns = round(discretization.dt * 1e9)
        self.steps = steps
        self.divergence_limit = float(divergence_limit)
        self.k = 0
        self.x = np.zeros(4)
        self.road = None           # (zr_k, zr'_k) once state k is complete
        self._next_road = None     # (zr_{k+1}, zr'_{k+1})
        self._force = None         # u_k

    def stamp_ns(self, k=None) -> int:
        """Sim time of step ``k`` (default: the current one) [ns]."""
        return (self.k if k is None else k) * self.dt_ns

    @property
    def state_ready(self) -> bool:
        """True once state k (x and the road under the wheel) is known."""
        return self.road is not None

    def expected_road_stamp(self) -> int:
        return 0 if self.road is None else self.stamp_ns(self.k + 1)

    def offer_road(self, stamp_ns: int, height: float, rate: float) -> str:
        """Take a road sample; return '' if accepted, else why it was not."""
        expected = self.expected_road_stamp()
        if stamp_ns != expected:
            return f'road sample stamped {stamp_ns} ns, expected {expected} ns'
        if self.road is None:
            self.road = (height, rate)
        else:
            self._next_road = (height, rate)
        return ''

    def offer_force(self, stamp_ns: int, force: float) -> str:
        """Take the actuator force; return '' if accepted, else why it was not."""
        expected = self.stamp_ns()
        if self.road is None or stamp_ns != expected:
            return f'actuator force stamped {stamp_ns} ns, expected {expected} ns'
        self._force = force
        return ''

    @property
    def step_ready(self) -> bool:
        return self._force is not None and self._next_road is not None

    def advance(self):
        """Integrate step k to k+1; return the Outcome if the episode ended, else None."""
        self.x = self.discretization.step(self.x, self._force, self.road[0], self._next_road[0])
        self.k += 1
        self.road, self._next_road, self._force = self._next_road, None, None
        if not all(math.isfinite(v) and abs(v) <= self.divergence_limit for v in self.x):
            return Outcome.DIVERGED
        if self.steps is not None and self.k >= self.steps:
            return Outcome.DONE
        return None

    def state_fields(self):
        """(positions, velocities) of the ``state`` message for step k."""
        z1, z1_rate, z2, z2_rate = self.x.tolist()
        height, rate = self.road
        return (z1, z2, height), (z1_rate, z2_rate, rate)
