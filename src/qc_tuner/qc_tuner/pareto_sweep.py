"""The Pareto sweep of a ride tuning: one tuning per road-holding weighting, each best measured
on the roads the tuning is judged on, the non-dominated set, and the fitted baselines' families
beside it on the same roads (``pareto.py`` holds the ROS-free front and picture)."""

from dataclasses import replace

import numpy as np

from qc_tuner.objectives import within_limits
from qc_tuner.offline import passive_metrics
from qc_tuner.pareto import dominated_by, non_dominated, normalised_pair, plot_front, weightings
from qc_tuner.study import Job, Study, refine
from qc_tuner.validation import validation_roads
from qc_tuner.verdict import measure_designs

__all__ = ['FAMILY_STEPS', 'sweep']


def sweep(run, result, fits) -> dict:
    """Tune once per weighting, measure each best on the roads the tuning is judged on (its
    validation roads, else its own), keep the non-dominated set (``pareto``) and draw it
    (``pareto_plot``) beside the baselines and the fitted ones' families on the same roads."""
    settings, options, specs, log = run.settings, run.options, run.specs, run.log
    measure = run.backend.measure
    judged = validation_roads(specs, options.validation_seeds) or \
        {spec.label: spec for spec in specs}
    on = 'validation' if result.section('validation') else 'training'
    judged_passive = {label: passive_metrics(spec) for label, spec in judged.items()}
    families = _feasible(_families(settings, fits), run.search.evaluate, len(specs))
    points = []
    for weight in weightings(options.pareto_points):
        weighted = replace(settings, objective=replace(settings.objective,
                                                       road_holding_weight=weight))
        log(f'pareto: tuning with road_holding_weight {weight:.4g}')
        evaluate = run.search.with_objective(weighted.objective).evaluate
        initial = settings.initial_positions(fits)
        member = _best_member(families, evaluate, settings)
        if member is not None and len(initial) < settings.pso.population:
            initial.append(member)  # the front starts where the families' best is
        tunings = [Study(weighted, evaluate, log, initial=initial)]
        tunings[0].run()
        if options.refine_iterations:
            tunings.append(refine(weighted, evaluate, tunings[0], options.refine_iterations,
                                   log))
        best = min((tuning.result() for tuning in tunings), key=lambda r: r['best_cost'])
        if within_limits(best['best_cost'], len(specs)):
            point = (best['best_gains'], settings.episode.state_convention)
            metrics = measure_designs({'point': point}, judged, measure,
                                      f'pareto_{len(points)}')['point']
            points.append({'road_holding_weight': weight, 'gains': best['best_gains'],
                           'cost': best['best_cost'], 'metrics': metrics})
    pairs = [normalised_pair(p['metrics'], judged_passive) for p in points]
    front = [points[i] for i in non_dominated(pairs)]
    measured = result.section('validation')['metrics'] if on == 'validation' else \
        {'tuned': result.section('best_metrics'), **result.section('baselines')}
    baselines = {name: normalised_pair(by_road, judged_passive)
                 for name, by_road in measured.items() if name != 'tuned'}
    swept = {}
    for name, (parameter, members) in families.items():
        metrics = measure_designs({f'{parameter} {value:.3g}': design
                                   for value, design in members}, judged, measure,
                                  f'family_{name}')
        swept[f'{name} over {parameter}'] = [
            (value, normalised_pair(metrics[f'{parameter} {value:.3g}'], judged_passive))
            for value, _ in members]
    others = {**baselines, **{f'{label} = {value:.3g}': pair for label, members in swept.items()
                              for value, pair in members}}
    dominated = {f'w = {p["road_holding_weight"]:.3g}': dominated_by(pair, others)
                 for p, pair in zip(points, pairs) if p in front}
    dominated = {point: names for point, names in dominated.items() if names}
    plot_front(options.pareto_plot, [(p['road_holding_weight'], pair) for p, pair in
                                        zip(points, pairs) if p in front], baselines, swept,
               f'the {on} roads')
    log(f'pareto: {len(front)} of {len(points)} weightings non-dominated on the {on} roads; '
        + (f'DOMINATED by a baseline: {dominated}; ' if dominated else
           'none dominated by a baseline or its family; ')
        + f"picture in {options.pareto_plot}")
    return {'pareto': front, 'pareto_plot': options.pareto_plot, 'pareto_roads': on,
            'pareto_families': {label: [{'parameter': value, 'comfort': pair[0],
                                         'road_holding': pair[1]} for value, pair in members]
                                for label, members in swept.items()},
            'pareto_dominated': dominated}


FAMILY_STEPS = (0.25, 0.5, 1.0, 2.0, 4.0)
"""The fitted skyhook's damping times these, and the fitted comfort LQR's rho2 times their
squares (the comfort-road-holding trade of each design an engineer would sweep)."""


def _families(settings, fits) -> dict:
    """``{name: (parameter, [(value, (gains, convention))])}``: the fitted designs swept."""
    from qc_controller.lqr import comfort_lqr_gains, skyhook_gains

    families = {}
    if 'skyhook' in fits:
        damping = fits['skyhook']['parameters']['damping']
        families['skyhook'] = ('c', [(damping * f, ([float(k) for k in skyhook_gains(
            damping * f)], 'deflection')) for f in FAMILY_STEPS])
    if 'comfort_lqr' in fits and settings.episode.state_convention == 'deflection':
        p = fits['comfort_lqr']['parameters']
        members = []
        for f in FAMILY_STEPS:
            rho2 = p['tyre_weight'] * f ** 2
            gains = comfort_lqr_gains(settings.episode.vehicle, p['travel_weight'], rho2,
                                      p['force_weight'])
            members.append((rho2, ([float(k) for k in gains], 'deflection')))
        families['comfort_lqr'] = ('rho2', members)
    return families


def _feasible(families, evaluate, roads: int) -> dict:
    """The members of ``families`` within the tuning's limits on its roads (what an engineer
    would pick from: the tuned front is held to those)."""
    kept = {}
    for name, (parameter, members) in families.items():
        costs = evaluate([Job(f'family_{name}_{i}', tuple(design[0]))
                          for i, (_, design) in enumerate(members)]) if members else []
        kept[name] = (parameter, [m for m, c in zip(members, costs)
                                  if within_limits(c, roads)])
    return kept


def _best_member(families, evaluate, settings):
    """The gains of the family member of the lowest cost under ``evaluate``, if the swarm's
    space holds it, else None."""
    if settings.search_space != 'gains':
        return None
    members = [design for _, designs in families.values() for _, design in designs
               if design[1] == settings.episode.state_convention or not any(
                   design[0][i] for i in (0, 2, 3))]
    if not members:
        return None
    costs = evaluate([Job(f'family_{i}', tuple(gains)) for i, (gains, _) in enumerate(members)])
    return list(members[int(np.argmin(costs))][0])


