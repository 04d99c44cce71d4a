"""Hrovat's comfort LQR: a position is [log10 rho1, log10 rho2, log10 r]
(``qc_controller.lqr.comfort_lqr_gains``, on the deflection state)."""

import numpy as np

from qc_tuner.spaces.base import SearchSpace, designed_gains

__all__ = ['ComfortLqrSpace']

COMFORT_LOWER = (-2.0, 0.0, -9.0)
COMFORT_UPPER = (8.0, 10.0, -2.0)


class ComfortLqrSpace(SearchSpace):
    name = 'comfort_lqr'
    dimensions = 3
    seeds = ('comfort_lqr',)
    needs_deflection = True

    def default_bounds(self, vehicle=None, objective: str = 'itse') -> tuple:
        return COMFORT_LOWER, COMFORT_UPPER

    def gains(self, positions, spec) -> np.ndarray:
        from qc_controller.lqr import comfort_lqr_gains

        return designed_gains(positions, self.dimensions,
                              lambda logs: comfort_lqr_gains(spec.vehicle, *(10.0 ** logs)))

    def seed_position(self, design: str, spec, fit: dict = None) -> list:
        return [float(np.log10(v)) for v in fit['parameters'].values()]
