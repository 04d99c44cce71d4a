"""Which suspension? The semi-active tuning's car beside the others a team could fit, on the
same validation roads and limits (ROS-free): the result's ``suspensions``.

Rows: the plain car (passive), the best fixed damping, the best semi-active design (the tuned
gains or a semi-active baseline, whichever rides best there), and the same car with a force
actuator instead (``ACTIVE_FORCE_LIMIT``, the damper's lag as the actuator's), without and with
``LOOKAHEAD_TIME`` of the road ahead. The active designs are the ones an engineer fits first
(the better of skyhook and the comfort LQR; the preview LQ), fitted to the tuning's objective on
its training roads, and measured on the plant's numerics (offline, the same to 1e-9 as over
DDS); the semi-active rows are the tuning's own measurements. Columns: Wk RMS over passive (the
mean over the roads), peak travel, RMS dynamic tyre load over the static load (mean), and the
energy the actuator used or the damper dissipated (``qc_analysis.ride_metrics.actuator_energy``,
the mean per episode).
"""

from dataclasses import replace
import math

import numpy as np

from qc_model.exact_step import ActuatorTyreOptions
from qc_tuner.baselines import fit_designs
from qc_tuner.offline import design_metrics, offline_design_cost

__all__ = ['ACTIVE_FORCE_LIMIT', 'LOOKAHEAD_TIME', 'SEMI_ACTIVE_DESIGNS', 'suspension_rows',
           'suspension_study', 'table_lines']

ACTIVE_FORCE_LIMIT = 2000.0
"""The force actuator the active rows have [N]: a car corner's (``./run.sh --tune ride``'s)."""
LOOKAHEAD_TIME = 0.2
"""The road the active car with look-ahead sees ahead [s] (``./run.sh --tune preview``'s)."""
SEMI_ACTIVE_DESIGNS = ('tuned', 'skyhook', 'comfort_lqr', 'fixed_damping', 'groundhook',
                       'hybrid', 'skyhook_passive', 'add', 'sh_add')
"""What the best semi-active row is chosen among (each a wanted force the damper follows)."""


def active_car(options: ActuatorTyreOptions) -> ActuatorTyreOptions:
    """The semi-active car's options with a force actuator in the damper's place."""
    return replace(options, actuator='active', force_limit=ACTIVE_FORCE_LIMIT)


def suspension_rows(designs: dict, passive: dict, travel_limit: float) -> list:
    """One row per ``{row: (design name, {road: metrics})}`` of ``designs``, its figures over
    the roads against ``passive`` (``{road: metrics}``)."""
    rows = []
    for row, (design, metrics) in designs.items():
        roads = list(passive)
        wk = [metrics[road]['wk_rms'] / passive[road]['wk_rms'] for road in roads]
        travel = max(metrics[road]['travel_peak'] for road in roads)
        rows.append({
            'suspension': row, 'design': design,
            'wk_rms_ratio': float(np.mean(wk)),
            'travel_peak': float(travel),
            'within_travel_limit': bool(travel_limit <= 0 or travel <= travel_limit),
            'tyre_load_rms_ratio': float(np.mean([metrics[r]['tyre_load_rms_ratio']
                                                  for r in roads])),
            # (the plain car has neither actuator nor controllable damper)
            'energy': None if row == 'passive' else
            float(np.mean([metrics[r]['actuator_energy'] for r in roads]))})
    return rows


def suspension_study(run, result, log) -> dict:
    """The result's ``suspensions`` for a tuning on a semi-active car, once validated."""
    validation, comparison = result.section('validation'), result.section('comparison')
    if not run.validation or not validation:
        return {}
    measured = validation['metrics']
    passive = {label: metrics for label, (_, metrics) in run.validation.items()}
    costs = comparison['cost']
    # among the designs that kept the limits on the roads they were fitted on
    kept = (comparison.get('training') or comparison)['within_limits']
    candidates = [name for name in SEMI_ACTIVE_DESIGNS if name in costs and name in measured
                  and kept.get(name, False)] or [name for name in SEMI_ACTIVE_DESIGNS
                                                 if name in costs and name in measured]
    semi = min(candidates,
               key=lambda name: costs[name] if math.isfinite(costs[name]) else math.inf)
    designs = {'passive': ('plain car, b1', measured['passive'])}
    if 'fixed_damping' in measured:
        designs['best fixed damping'] = ('fixed_damping', measured['fixed_damping'])
    designs['semi-active'] = (semi, measured[semi])
    log('which suspension: fitting the active car\'s designs offline on the training roads')
    car = run.settings.episode.realistic
    for row, realistic, names in (
            ('active', replace(car, actuator=active_car(car.actuator)), ('skyhook',
                                                                           'comfort_lqr')),
            (f'active, {LOOKAHEAD_TIME:g} s look-ahead',
             replace(car, actuator=active_car(car.actuator), lookahead_time=LOOKAHEAD_TIME),
             ('preview_lq',))):
        specs = [replace(spec, realistic=realistic) for spec in run.specs]
        cost = offline_design_cost(specs, run.settings.objective, run.passive)
        fits = fit_designs(names, specs[0], cost, run.options.skyhook_bounds, log)
        name = min(fits, key=lambda n: fits[n]['cost'])
        fit = fits[name]
        designs[row] = (name, {label: design_metrics(replace(spec, realistic=realistic),
                                                     fit['gains'], fit['state_convention'])
                               for label, (spec, _) in run.validation.items()})
    rows = suspension_rows(designs, passive, run.settings.objective.travel_limit)
    for line in table_lines(rows):
        log(line)
    return {'suspensions': {'roads': list(passive),
                            'travel_limit': run.settings.objective.travel_limit,
                            'active_force_limit': ACTIVE_FORCE_LIMIT,
                            'lookahead_time': LOOKAHEAD_TIME, 'rows': rows}}


def table_lines(rows) -> list:
    """The study as text lines (the log's and the report's)."""
    lines = ['which suspension (validation roads): Wk RMS / passive, peak travel [m], RMS '
             'dynamic tyre load / static, energy [J per episode]']
    for row in rows:
        lines.append(f"  {row['suspension']:<24} {row['design']:<16} "
                     f"{row['wk_rms_ratio']:6.3f}  {row['travel_peak']:6.3f}"
                     f"{'' if row['within_travel_limit'] else '!'}  "
                     f"{row['tyre_load_rms_ratio']:6.3f}  {_energy(row['energy']):>8}")
    return lines


def _energy(value) -> str:
    return '-' if value is None else f'{value:.1f}'
