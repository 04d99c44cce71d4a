"""The skyhook damper ``u = -c z1'``, c fitted by a bounded search on a log scale (a grid,
then two finer ones around its best)."""

import math

from qc_controller.lqr import skyhook_gains
from qc_tuner.baselines.base import Baseline, fit_on_log_line

__all__ = ['Skyhook', 'fit_skyhook', 'skyhook_upper']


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
    best, best_cost = fit_on_log_line(cost, design, lower, upper, points)
    return {'gains': [float(k) for k in skyhook_gains(best)], 'state_convention': 'deflection',
            'parameters': {'damping': float(best)}, 'cost': float(best_cost)}


class Skyhook(Baseline):
    name = 'skyhook'
    space = 'gains'
    fitted = True

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        return fit_skyhook(design_cost, *skyhook_bounds, points=8 if coarse else 16)
