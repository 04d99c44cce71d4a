"""The designs a suspension engineer fits by hand, fitted to the tuning's own objective, roads,
limits and car (ROS-free; the episodes are run by a callable).

``skyhook``: ``u = -c z1'``, c by a bounded search on a log scale (a grid, then two finer
ones around its best). ``comfort_lqr``: Hrovat's LQR (``qc_controller.lqr.comfort_lqr_gains``),
rho1, rho2 and r by a log-spaced grid, then a finer one around its best. Both are scored by
``cost(designs)``, the tuning's cost (limits included) of each ``(gains, state_convention)``,
the mean over the tuning's roads: the offline backend where it models the car, the middleware
otherwise.
"""

import itertools
import math

import numpy as np

from qc_controller.lqr import comfort_lqr_gains, skyhook_gains

__all__ = ['COMFORT_LQR_GRID', 'FITTED', 'fit_comfort_lqr', 'fit_skyhook', 'skyhook_upper']

FITTED = ('skyhook', 'comfort_lqr')
COMFORT_LQR_GRID = {'travel_weight': (1.0, 6.0), 'tyre_weight': (2.0, 8.0),
                    'force_weight': (-7.0, -4.0)}
"""log10 ranges of rho1 [1/s^4], rho2 [1/s^4] and r [(m/s^2)^2/N^2] the comfort LQR is fitted
over: travel of centimetres and tyre deflection of millimetres cost about as much as 1 m/s^2
of body acceleration at the grid's middle; r from nothing beside the acceleration's own 1/M1^2
(1.1e-5 for the paper's car) to ten times it."""


def skyhook_upper(vehicle, dt: float) -> float:
    """The default largest skyhook damping [N s/m]: 50 times the body's critical damping on
    its spring, ``2 sqrt(k1 M1)`` (what an ideal actuator can use on a smooth road), but at
    most ``M1 / dt``: a sampled skyhook ``u_k = -c z1'_k`` held over ``dt`` turns the body's
    rate unstable near ``c = 2 M1 / dt``, so this keeps a gain margin of 2 to that edge (a fit
    would otherwise ride on it)."""
    return min(100.0 * math.sqrt(vehicle.suspension_stiffness * vehicle.sprung_mass),
               vehicle.sprung_mass / dt)


def fit_skyhook(cost, lower: float, upper: float, points: int = 16) -> dict:
    """The skyhook damping in ``[lower, upper]`` [N s/m] (``0 < lower < upper``) of the least
    ``cost``: ``{'gains', 'state_convention', 'parameters': {'damping'}, 'cost'}``."""
    if not (0.0 < lower < upper and math.isfinite(upper)):
        raise ValueError(f'skyhook bounds [{lower!r}, {upper!r}] N s/m must satisfy '
                         '0 < lower < upper')
    def design(c):
        return skyhook_gains(c), 'deflection'
    best, best_cost = _least(cost, np.geomspace(lower, upper, points), design)
    step = (upper / lower) ** (1.0 / (points - 1))
    for _ in range(2):  # the best is often at a limit's edge: home in on it
        finer = np.geomspace(max(lower, best / step), min(upper, best * step), points)
        best, best_cost = min([(best, best_cost), _least(cost, finer, design)],
                              key=lambda pair: pair[1])
        step = step ** (2.0 / (points - 1))
    return {'gains': [float(k) for k in skyhook_gains(best)], 'state_convention': 'deflection',
            'parameters': {'damping': float(best)}, 'cost': float(best_cost)}


def fit_comfort_lqr(vehicle, cost, points: int = 5) -> dict:
    """The comfort LQR of the least ``cost`` over ``COMFORT_LQR_GRID`` (``points`` per
    decade-range axis, then 3 per axis at a third of the grid's step around the best):
    ``{'gains', 'state_convention', 'parameters': {'travel_weight', 'tyre_weight',
    'force_weight'}, 'cost'}``."""
    axes = [np.linspace(low, high, points) for low, high in COMFORT_LQR_GRID.values()]
    steps = [(high - low) / (points - 1) for low, high in COMFORT_LQR_GRID.values()]
    best, best_cost = _least(cost, list(itertools.product(*axes)),
                             lambda logs: _comfort(vehicle, logs))
    around = [np.array([-1.0, 0.0, 1.0]) * step / 3.0 + centre
              for centre, step in zip(best, steps)]
    best, best_cost = min([(best, best_cost), _least(
        cost, list(itertools.product(*around)), lambda logs: _comfort(vehicle, logs))],
        key=lambda pair: pair[1])
    gains, _ = _comfort(vehicle, best)
    return {'gains': [float(k) for k in gains], 'state_convention': 'deflection',
            'parameters': {name: float(10.0 ** value)
                           for name, value in zip(COMFORT_LQR_GRID, best)},
            'cost': float(best_cost)}


def _comfort(vehicle, logs):
    rho1, rho2, r = (10.0 ** float(value) for value in logs)
    return comfort_lqr_gains(vehicle, rho1, rho2, r), 'deflection'


def _least(cost, candidates, design):
    """The candidate of the least cost and that cost (the first of equal ones)."""
    candidates = list(candidates)
    costs = np.asarray(cost([design(c) for c in candidates]), dtype=float)
    index = int(np.argmin(np.where(np.isnan(costs), np.inf, costs)))
    return candidates[index], float(costs[index])
