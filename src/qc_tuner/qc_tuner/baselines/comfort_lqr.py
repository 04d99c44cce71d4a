"""Hrovat's comfort LQR (``qc_controller.lqr.comfort_lqr_gains``): rho1, rho2 and r fitted by
a log-spaced grid, then a finer one around its best."""

from qc_controller.lqr import comfort_lqr_gains
from qc_tuner.baselines.base import Baseline, fit_on_grid

__all__ = ['COMFORT_LQR_GRID', 'ComfortLqr', 'fit_comfort_lqr']

COMFORT_LQR_GRID = {'travel_weight': (1.0, 6.0), 'tyre_weight': (2.0, 8.0),
                    'force_weight': (-7.0, -4.0)}
"""log10 ranges of rho1 [1/s^4], rho2 [1/s^4] and r [(m/s^2)^2/N^2] the comfort LQR is fitted
over: travel of centimetres and tyre deflection of millimetres cost about as much as 1 m/s^2
of body acceleration at the grid's middle; r from nothing beside the acceleration's own 1/M1^2
(1.1e-5 for the paper's car) to ten times it."""


def fit_comfort_lqr(vehicle, cost, points: int = 5) -> dict:
    """The comfort LQR of the least ``cost`` over ``COMFORT_LQR_GRID`` (``points`` per
    decade-range axis, then 3 per axis at a third of the grid's step around the best):
    ``{'gains', 'state_convention', 'parameters': {'travel_weight', 'tyre_weight',
    'force_weight'}, 'cost'}``."""
    best, best_cost = fit_on_grid(cost, lambda logs: _comfort(vehicle, logs),
                                  COMFORT_LQR_GRID, points)
    gains, _ = _comfort(vehicle, best)
    return {'gains': [float(k) for k in gains], 'state_convention': 'deflection',
            'parameters': {name: float(10.0 ** value)
                           for name, value in zip(COMFORT_LQR_GRID, best)},
            'cost': float(best_cost)}


def _comfort(vehicle, logs):
    rho1, rho2, r = (10.0 ** float(value) for value in logs)
    return comfort_lqr_gains(vehicle, rho1, rho2, r), 'deflection'


class ComfortLqr(Baseline):
    name = 'comfort_lqr'
    space = 'comfort_lqr'
    fitted = True

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        return fit_comfort_lqr(spec.vehicle, design_cost, points=3 if coarse else 5)
