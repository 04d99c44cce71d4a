"""The obvious controllers a tuned one must beat, and by how much it does (ROS-free).

The baselines are the passive car (K = 0) and the plain LQR, Q = 1000 I, R = 1e-4, designed by
python-control on the paper's absolute state and on the deflection state. The tuner measures
each on every road of the tuning, the same way it measures the tuned gains, and scores them
with the tuning's objective; ``compare`` says by how much the tuned gains win.
"""

import math

import numpy as np

from qc_controller.lqr import lqr_gains
from qc_model.conventions import StateConvention
from qc_tuner.tuning import DESIGN_Q, DESIGN_R

__all__ = ['BASELINES', 'LQR_BASELINES', 'baseline_designs', 'compare', 'format_change']

BASELINES = ('passive', 'lqr_absolute', 'lqr_deflection')
LQR_BASELINES = ('lqr_absolute', 'lqr_deflection')


def baseline_designs(vehicle) -> dict:
    """``{name: (gains (4,), state_convention)}`` of BASELINES for ``vehicle``."""
    designs = {'passive': ([0.0] * 4, 'absolute')}
    for convention in StateConvention:
        gains = lqr_gains(vehicle, [DESIGN_Q] * 4, DESIGN_R, convention)
        designs[f'lqr_{convention.value}'] = ([float(k) for k in gains], convention.value)
    return designs


def _change(tuned, base):
    """The tuned cost against ``base`` in % (negative: the tuned gains do better)."""
    if not (math.isfinite(tuned) and math.isfinite(base)) or base == 0:
        return None
    return 100.0 * (tuned / base - 1.0)


def format_change(percent) -> str:
    """A ``compare`` percentage as printed: ``-14.3 %``, or ``n/a``."""
    return 'n/a' if percent is None else f'{percent:+.1f} %'


def compare(objective, tuned: dict, baselines: dict, passive: dict) -> dict:
    """The tuned gains against the baselines on the tuning's objective.

    Parameters
    ----------
    objective : Objective
        The tuning's objective.
    tuned : dict
        ``{road: metrics}`` of the tuned gains (``objectives.episode_metrics``).
    baselines : dict
        ``{baseline: {road: metrics}}`` of BASELINES (passive and at least one LQR).
    passive : dict
        ``{road: metrics}`` the ride objective normalises by.

    Returns
    -------
    dict
        ``cost``: ``{controller: mean objective over the roads}`` (``Objective.raw_cost``: the
        value itself, limits aside); ``within_limits``: ``{controller: bool}`` on every road;
        ``best_lqr``: the LQR baseline with the lower cost; ``vs_passive_percent`` and
        ``vs_best_lqr_percent``: the tuned cost's change against them (negative: better);
        ``force_peak``: ``{controller: largest peak |u| over the roads}`` [N].
    """
    controllers = {'tuned': tuned, **baselines}
    cost = {name: float(np.mean([objective.raw_cost(metrics, passive.get(road))
                                 for road, metrics in by_road.items()]))
            for name, by_road in controllers.items()}
    # (on an estimate only the deflection LQR is measured: there are no absolute heights)
    best_lqr = min((name for name in LQR_BASELINES if name in cost), key=lambda name: cost[name])
    return {'objective': objective.name, 'cost': cost,
            'within_limits': {name: bool(all(objective.violation(m) == 0
                                             for m in by_road.values()))
                              for name, by_road in controllers.items()},
            'best_lqr': best_lqr,
            'vs_passive_percent': _change(cost['tuned'], cost['passive']),
            'vs_best_lqr_percent': _change(cost['tuned'], cost[best_lqr]),
            'force_peak': {name: max(m['force_peak'] for m in by_road.values())
                           for name, by_road in controllers.items()}}
