"""The controllers a tuned one must beat, and by how much it does (ROS-free).

The baselines (``qc_tuner.baselines``) are measured on every road of the tuning (and of its
validation), the same way as the tuned gains, and scored with the tuning's objective;
``compare`` says by how much the tuned gains win.
"""

import math

from qc_common.written import written
from qc_tuner.baselines import LQR_BASELINES

__all__ = ['change_percent', 'compare', 'format_change', 'verdict_lines']


def change_percent(tuned, base):
    """The tuned cost against ``base`` in % (negative: the tuned gains do better)."""
    if not (math.isfinite(tuned) and math.isfinite(base)) or base == 0:
        return None
    return 100.0 * (tuned / base - 1.0)


def format_change(percent) -> str:
    """A ``compare`` percentage as printed: ``-14.3 %``, or ``n/a``."""
    return 'n/a' if percent is None else f'{percent:+.1f} %'


def compare(objective, tuned: dict, baselines: dict, passive: dict,
            feasible_only: bool = True, eligible=None) -> dict:
    """The tuned gains against the baselines on the tuning's objective.

    Parameters
    ----------
    objective : Objective
        The tuning's objective.
    tuned : dict
        ``{road: metrics}`` of the tuned gains (``objectives.episode_metrics``).
    baselines : dict
        ``{baseline: {road: metrics}}`` of the baselines (passive and at least one plain LQR).
    passive : dict
        ``{road: metrics}`` the ride objective normalises by.
    feasible_only : bool
        The best baseline is the best within the limits (on the training roads, where the
        fitted ones are fitted within them); False: the best of all, each broken limit listed
        (on roads the designs never saw).
    eligible : iterable, optional
        The baselines that may be the best (on roads they never saw: those within the limits
        where they were fitted, since a design that breaks them there is none an engineer
        keeps); None, or none of them measured: all.

    Returns
    -------
    dict
        ``cost``: ``{controller: objective over the roads}`` (``Objective.raw_cost``: the
        value itself, limits aside; combined by ``Objective.combined`` over several cars);
        ``within_limits``: ``{controller: bool}`` on every road;
        ``best_lqr``: the LQR baseline with the lower cost; ``best_baseline``: the baseline of
        the lowest cost (with ``feasible_only``, among those within the limits, if any is);
        ``vs_passive_percent``, ``vs_best_lqr_percent`` and ``vs_best_baseline_percent``: the
        tuned cost's change against them (negative: better); ``force_peak``:
        ``{controller: largest peak |u| over the roads}`` [N]; ``broken_limits``:
        ``{controller: [the limits it breaks on some road]}``.
    """
    controllers = {'tuned': tuned, **baselines}
    cost = {name: float(objective.combined({
        road: objective.raw_cost(metrics, passive.get(road)) for road, metrics in by_road.items()}))
        for name, by_road in controllers.items()}
    # (on an estimate only the deflection LQR is measured: there are no absolute heights)
    best_lqr = min((name for name in LQR_BASELINES if name in cost), key=lambda name: cost[name])
    broken = {name: sorted({limit for m in by_road.values()
                            for limit in objective.broken_limits(m)})
              for name, by_road in controllers.items()}
    allowed = [name for name in baselines if eligible is None or name in set(eligible)] \
        or list(baselines)
    feasible = [name for name in allowed if not broken[name] or not feasible_only] or allowed
    best_baseline = min(feasible, key=lambda name: cost[name])
    return {'objective': objective.name, 'cost': cost,
            'within_limits': {name: not broken[name] for name in controllers},
            'broken_limits': broken,
            'best_lqr': best_lqr, 'best_baseline': best_baseline,
            'vs_passive_percent': change_percent(cost['tuned'], cost['passive']),
            'vs_best_lqr_percent': change_percent(cost['tuned'], cost[best_lqr]),
            'vs_best_baseline_percent': change_percent(cost['tuned'], cost[best_baseline]),
            'force_peak': {name: max(m['force_peak'] for m in by_road.values())
                           for name, by_road in controllers.items()}}


def verdict_lines(result) -> list:
    """What the tuned gains are worth, in words: first, if they lose to a baseline on the
    roads they are judged on, that they do."""
    comparison = result['comparison']
    on = comparison.get('on', 'training')
    best, change = comparison['best_baseline'], comparison['vs_best_baseline_percent']
    lines = []
    parameters = result.get('best_parameters')
    if change is not None and change > 0:
        lines.append(f'the tuned {"gains" if parameters is None else "parameters"} LOSE to '
                     f'{best} on the {on} roads by {format_change(change)}')
    point = f'K = {written(result["best_gains"])}' if parameters is None else ', '.join(
        f'{name} = {written(value)}' for name, value in parameters.items())
    lines.append(f'tuned {point} (cost {result["best_cost"]:.6g}); on the '
                 f'{on} roads {format_change(change)} against the best baseline ({best}), '
                 f'{format_change(comparison["vs_passive_percent"])} against passive')
    if 'best_without_lookahead' in comparison:  # a law that sees the road ahead
        lines.append(f'on the {on} roads '
                     f'{format_change(comparison["vs_best_without_lookahead_percent"])} against '
                     f'the best design without look-ahead ({comparison["best_without_lookahead"]})')
    mpc = result.get('mpc')
    if mpc:  # the MPC of the same weights, beside a tuned law
        tuned_broken = comparison.get('broken_limits', {}).get('tuned', [])
        lines.append(f'mpc with the same ride_weights (horizon {mpc["parameters"]["mpc_horizon"]}'
                     f' steps) on the {mpc["on"]} roads: cost {mpc["cost"]:.6g}, '
                     f'{format_change(mpc["vs_tuned_percent"])} against the tuned preview_lq, '
                     f'peak travel {mpc["travel_peak"]:.3g} m; limits broken: '
                     f'{", ".join(mpc["broken_limits"]) or "none"} (the tuned preview_lq: '
                     f'{", ".join(tuned_broken) or "none"})')
    training = comparison.get('training')
    if training is not None:
        lines.append(f'on the training roads {format_change(training["vs_best_baseline_percent"])}'
                     f' against the best baseline ({training["best_baseline"]})')
    return lines
