"""The designs an engineer fits first for a semi-active damper (``actuator: semi_active``),
each the force it asks the damper for, ``u = -K x`` on the deflection state (the plant sets
the coefficient that comes nearest, ``qc_model.semi_active``):

- ``fixed_damping``: a passive damper tuned, ``u = -c (z1' - z2')``, c within the range;
- ``groundhook``: a damper from the wheel to the ground, ``u = c_g z2'``;
- ``hybrid``: skyhook and groundhook together, ``u = -c_s z1' + c_g z2'``;
- ``skyhook_passive``: skyhook with a passive part, ``u = -c_s z1' - c_0 (z1' - z2')``, which
  keeps the travel in check where the plain skyhook lets the damper fall to ``c_min``.

The plain skyhook and the comfort LQR (``skyhook``, ``comfort_lqr``) are fitted on this car as
on any: through the damper they are the clipped skyhook and the clipped comfort LQR.
"""

import math

import numpy as np

from qc_tuner.baselines.base import Baseline, fit_on_grid, fit_on_log_line

__all__ = ['FixedDamping', 'Groundhook', 'Hybrid', 'SemiActiveBaseline', 'SkyhookPassive',
           'wanted_force_range']


def wanted_force_range(spec) -> tuple:
    """``(lower, upper)`` [N s/m] a sky- or groundhook coefficient is fitted in: a tenth of
    ``c_min`` (mostly the softest damper) to ten times ``c_max`` (mostly the hardest)."""
    low, high = spec.realistic.actuator.damping_range
    return low / 10.0, high * 10.0


class SemiActiveBaseline(Baseline):
    """A design to beat only on a semi-active car."""

    space = 'gains'
    fitted = True

    def applies(self, spec) -> bool:
        return spec.realistic.actuator.semi_active

    @staticmethod
    def _fit(gains, parameters, cost) -> dict:
        return {'gains': [float(k) for k in gains], 'state_convention': 'deflection',
                'parameters': {k: float(v) for k, v in parameters.items()},
                'cost': float(cost)}


class FixedDamping(SemiActiveBaseline):
    name = 'fixed_damping'

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        low, high = spec.realistic.actuator.damping_range
        def design(c):
            return [0.0, float(c), 0.0, -float(c)], 'deflection'
        if high <= low:
            best, cost = low, float(design_cost([design(low)])[0])
        else:
            best, cost = fit_on_log_line(design_cost, design, low, high, 8 if coarse else 16)
        return self._fit(design(best)[0], {'damping': best}, cost)


class Groundhook(SemiActiveBaseline):
    name = 'groundhook'

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        def design(c):
            return [0.0, 0.0, 0.0, -float(c)], 'deflection'
        best, cost = fit_on_log_line(design_cost, design, *wanted_force_range(spec),
                                     8 if coarse else 16)
        return self._fit(design(best)[0], {'ground_damping': best}, cost)


class _TwoDampers(SemiActiveBaseline):
    """A design of two coefficients, fitted on a grid of their logarithms."""

    axes = ()

    def gains(self, first: float, second: float) -> list:
        raise NotImplementedError

    def grid(self, spec) -> dict:
        lower, upper = (math.log10(c) for c in wanted_force_range(spec))
        return {self.axes[0]: (lower, upper), self.axes[1]: (lower, upper)}

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        def design(logs):
            return self.gains(*(10.0 ** np.asarray(logs, dtype=float))), 'deflection'
        best, cost = fit_on_grid(design_cost, design, self.grid(spec), 4 if coarse else 6)
        values = 10.0 ** np.asarray(best, dtype=float)
        return self._fit(design(best)[0], dict(zip(self.axes, values)), cost)


class Hybrid(_TwoDampers):
    name = 'hybrid'
    axes = ('sky_damping', 'ground_damping')

    def gains(self, sky, ground):
        return [0.0, float(sky), 0.0, -float(ground)]


class SkyhookPassive(_TwoDampers):
    name = 'skyhook_passive'
    axes = ('sky_damping', 'passive_damping')

    def grid(self, spec) -> dict:
        low, high = spec.realistic.actuator.damping_range
        grid = super().grid(spec)
        grid['passive_damping'] = (math.log10(low), math.log10(max(high, low * 1.001)))
        return grid

    def gains(self, sky, passive):
        return [0.0, float(sky) + float(passive), 0.0, -float(passive)]
