"""The report's tuning section: what a tuner result's gains are worth against the designs an
engineer would use, on the roads they were judged on (validation, when the tuning had them)
with the training figures beside."""

import math

__all__ = ['tuning_section', 'verdict_line']


def verdict_line(result: dict) -> str:
    """One line: whether the tuned gains beat the best baseline, where and by how much; it
    says first when they lose."""
    comparison = result['comparison']
    on = comparison.get('on', 'training')
    best = comparison.get('best_baseline', comparison.get('best_lqr'))
    change = comparison.get('vs_best_baseline_percent', comparison.get('vs_best_lqr_percent'))
    where = (f"{len(result.get('validation', {}).get('roads', {}))} roads the tuning never saw"
             if on == 'validation' else 'the tuning\'s own roads')
    if change is None:
        return f'**The tuned gains could not be compared with {best}** on {where}.'
    if change > 0:
        return (f'**The tuned gains LOSE to `{best}` by {change:+.1f} %** on {where} '
                f"(objective `{comparison['objective']}`).")
    return (f'**The tuned gains beat the best baseline, `{best}`, by {-change:.1f} %** on '
            f"{where} (objective `{comparison['objective']}`).")


def tuning_section(result: dict) -> str:
    """Markdown: the verdict, then each controller's cost on the judged roads and on the
    training roads, with each baseline's design."""
    comparison = result['comparison']
    training = comparison.get('training', comparison)
    judged_on = comparison.get('on', 'training')
    settings = result.get('settings', {})
    roads = ', '.join(settings.get('roads') or [settings.get('road', {}).get('profile', '?')])
    car = _car(settings.get('plant', {}))
    cost, peaks = comparison['cost'], comparison['force_peak']
    broken = comparison.get('broken_limits', {})
    best = comparison.get('best_baseline', comparison.get('best_lqr'))
    lines = ['## Tuning', '', verdict_line(result), '',
             f"Objective `{comparison['objective']}`, tuned on {roads} (mean over the roads) "
             f'on {car}; every figure measured by the tuner '
             f"({result.get('measured_by', 'middleware')}). "]
    if judged_on == 'validation':
        validation = result['validation']
        lines[-1] += (f"Judged on {', '.join(validation['roads'])} (validation seeds "
                      f"{validation.get('seeds')}), without the limit penalties: a limit a "
                      'design breaks there is listed beside it.')
    lines[-1] += ' Negative percentages: lower (better) than that controller.'
    lines += ['', f'| controller | design | {judged_on} | vs passive | vs {best} | training '
              f'| peak force [N] | limits broken |', '|---|---|---:|---:|---:|---:|---:|---|']
    designs = result.get('baseline_designs', {})
    for name in cost:
        design = _design(designs.get(name)) if name != 'tuned' else 'tuned'
        lines.append(f"| {name} | {design} | {cost[name]:.4g} "
                     f"| {_percent(cost[name], cost['passive'])} "
                     f"| {_percent(cost[name], cost[best])} "
                     f"| {training['cost'].get(name, math.nan):.4g} | {peaks[name]:.0f} "
                     f"| {', '.join(broken.get(name, [])) or 'none'} |")
    law = (result.get('best_parameters') or {}).get('/controller:ride_weights')
    if law:
        weights = ', '.join(f'{w:.4g}' for w in law)
        lines += ['', f"Tuned: law `preview_lq` with ride_weights [{weights}], "
                  f"{settings.get('plant', {}).get('lookahead_time', 0):g} s of look-ahead."]
    elif result.get('best_gains'):
        gains = ', '.join(f'{k:.5g}' for k in result['best_gains'])
        lines += ['', f"Tuned K = [{gains}] on the `{settings.get('state_convention', '?')}` "
                  'state.']
    expected = result.get('expected')
    if expected:
        lines += ['', f"Expected on the ideal car on ISO 8608 class {expected['iso_class']} at "
                  f"{expected['speed']:g} m/s (PSD method, seed-free): "
                  + '; '.join(f"{name} {figures['wk_rms']:.3g} m/s^2 Wk RMS"
                              for name, figures in expected['designs'].items() if figures)
                  + '.']
    lines += _suspensions(result.get('suspensions'))
    pictures = [f'`{name}` ({what})' for key, name, what in (
        ('linear_plot', 'tuning_linear.png', 'transmissibilities and expected ride against '
         'speed on ISO 8608 classes B-D'),
        ('pareto_plot', 'tuning_pareto.png', 'comfort against road holding, beside the '
         "baselines and their families")) if result.get(key)]
    if pictures:
        lines += ['', 'In the recording: ' + '; '.join(pictures) + '.']
    return '\n'.join(lines) + '\n\n'


def _suspensions(study) -> list:
    """The which-suspension table of a semi-active tuning, if it has one."""
    if not study:
        return []
    lines = ['', '### Which suspension?', '',
             f"On the validation roads ({', '.join(study['roads'])}), travel limit "
             f"{study['travel_limit']:g} m; active: a {study['active_force_limit']:g} N force "
             'actuator with the damper\'s lag in its place, designs fitted on the training '
             'roads. Energy: what the actuator used or the damper dissipated, per episode.', '',
             '| suspension | design | Wk RMS / passive | peak travel [m] | RMS dynamic tyre '
             'load / static | energy [J] |', '|---|---|---:|---:|---:|---:|']
    for row in study['rows']:
        over = '' if row['within_travel_limit'] else ' (over the limit)'
        lines.append(f"| {row['suspension']} | {row['design']} | {row['wk_rms_ratio']:.3f} | "
                     f"{row['travel_peak']:.3f}{over} | {row['tyre_load_rms_ratio']:.3f} | "
                     f"{'—' if row['energy'] is None else format(row['energy'], '.1f')} |")
    return lines


def _car(plant: dict) -> str:
    parts = []
    if plant.get('actuator') == 'semi_active':
        low, high = plant.get('damping_range', ('?', '?'))
        parts.append(f'a semi-active damper of [{low:g}, {high:g}] N s/m in place of b1')
    if plant.get('force_limit'):
        parts.append(f"an actuator of at most {plant['force_limit']:g} N")
    if plant.get('actuator_time_constant'):
        what = 'valve' if plant.get('actuator') == 'semi_active' else 'actuator'
        parts.append(f"a {1000 * plant['actuator_time_constant']:g} ms {what} lag")
    if plant.get('tire_lift_off'):
        parts.append('a wheel that can lift off')
    return ', '.join(parts) if parts else 'the ideal car (ideal actuator, tyre that holds)'


def _design(design) -> str:
    if not design:
        return '—'
    parameters = design.get('parameters') or {}
    if not parameters:
        if design.get('law'):
            return design['law']['law']
        return 'K = 0' if not any(design.get('gains', [])) else 'fixed gains'
    if design.get('law'):
        return f"{design['law']['law']} " + ', '.join(f'{name} {value:.4g}'
                                                      for name, value in parameters.items())
    return ', '.join(f'{name} {value:.4g}' for name, value in parameters.items())


def _percent(value, base) -> str:
    if not (math.isfinite(value) and math.isfinite(base)) or base == 0:
        return '—'
    return f'{100.0 * (value / base - 1.0):+.1f} %'
