"""One tuner run, start to end: the baselines fitted, the swarm (on the workers, or offline
first and confirmed on them), the best gains and every baseline measured on the training
roads and on roads the tuning never saw, the Pareto sweep, and the result file.

Called by ``qc_tuner.tuner_node`` with its node, spinner and checked settings.
"""

import math
import os
import time

import numpy as np

from qc_analysis.linear_response import expected_ride, plot_linear_view
from qc_tuner.baselines import design_parameters
from qc_tuner.comparison import compare, verdict_lines
from qc_tuner.objectives import within_limits
from qc_tuner.offline import modelled_offline, offline_episode_metrics
from qc_tuner.pareto_sweep import sweep
from qc_tuner.recording import record_best, recording_validation
from qc_tuner.results import software_versions, write_result
from qc_tuner.runners import evaluator, measurer
from qc_tuner.stages import describe_objective, designs_to_beat, fit_baselines, start_tuning
from qc_tuner.study import Job, refine
from qc_tuner.validation import validation_roads
from qc_tuner.verdict import measure_designs, passive_metrics, validate
from qc_tuner.workers import TunerError, WorkerPool

__all__ = ['CONFIRMED', 'tune']

CONFIRMED = 8
"""Candidates of an offline-first search measured over DDS, the best personal bests."""


def tune(node, spinner, settings, options) -> int:
    log = node.get_logger().info
    started = time.monotonic()
    for path in (options.output, options.checkpoint):  # checked: they can be made
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    specs = settings.road_specs()
    objective = settings.objective
    # the ride objective's normaliser, the same number for both backends (offline is exact)
    passive = {spec.label: passive_metrics(spec) for spec in specs}
    pool = None
    if options.backend != 'offline':
        pool = WorkerPool(node, spinner, options.workers, specs[0], log,
                          options.answer_timeout, options.episode_timeout, objective,
                          options.score_from)
        pool.connect(options.connect_timeout)
        pool.use_road(specs[0], passive[specs[0].label])
    evaluate = evaluator(pool, specs, objective, passive)
    search = evaluator(None, specs, objective, passive) if options.offline_first \
        else evaluate
    measure = measurer(pool)
    fits = fit_baselines(settings, options, specs, passive, measure, log)
    tuning = start_tuning(settings, options, search, fits, log)
    _announce(settings, options, log)
    result = tuning.run()
    tunings = [tuning]
    if options.refine_iterations:
        tunings.append(refine(settings, search, tuning, options.refine_iterations, log))
        result.update(_refined(result, tunings[1]))
    result['backend'] = options.backend
    if pool is not None:
        result['score_from'] = options.score_from
    result['search_backend'] = 'offline' if options.offline_first else options.backend
    result['versions'] = software_versions()
    if options.offline_first and pool is not None:
        result.update(_confirm(tunings, evaluate, result, log))
    if pool is not None:
        result['workers'] = {'used': [w.namespace or '/' for w in pool.workers] + [
            d.split(':', 1)[0] for d in pool.dropped], 'dropped': pool.dropped,
            'episodes_rerun': pool.reruns}
        for episode in result['episodes']:
            episode['worker'] = pool.assignments.get(episode['name'])
    if not within_limits(result['best_cost'], len(specs)):
        write_result(options.output, result)
        raise TunerError(_infeasible(objective, specs, result, options.output))
    designs = designs_to_beat(settings, fits)
    result.update(_measure(spinner, pool, settings, options, result, passive, designs, fits,
                           measure))
    if options.validation_seeds:
        result.update(_validate(pool, settings, options, result, designs, measure, log))
    result.update(_expected(settings, designs, result, options))
    if options.pareto_points:
        result.update(sweep(pool, settings, options, passive, result, fits, log))
    result['tuning_wall_time'] = round(time.monotonic() - started, 3)
    write_result(options.output, result)
    for line in verdict_lines(result):
        log(line)
    log(f'result in {options.output}; {time.monotonic() - started:.1f} s in all')
    return 0


def _announce(settings, options, log) -> None:
    spec, specs = settings.episode, settings.road_specs()
    log(f'tuning {settings.search_space} by {settings.describe_search()} x {len(specs)} '
        f'road(s) ({", ".join(s.label for s in specs)}), '
        f'episodes of {spec.steps} steps (dt {spec.dt} s, {spec.duration} s), objective '
        f'{describe_objective(settings.objective, spec)}, car: '
        f'{spec.realistic.actuator.describe() or "ideal actuator and tyre"}, seed '
        f'{settings.pso.seed}'
        + (f', seeded with {", ".join(settings.seed_designs)}' if settings.seed_designs else '')
        + f', backend {options.backend}'
        + (' (searching offline first, the best confirmed over DDS)'
           if options.offline_first else ''))


def _refined(result, refinement) -> dict:
    """The result's best after the refinement, and its own record (``refine``)."""
    refined = refinement.result()
    out = {'refine': {name: refined[name] for name in ('best_gains', 'best_cost', 'history',
                                                       'episodes_scored')}}
    out['refine']['bounds'] = [list(refinement.settings.pso.lower),
                               list(refinement.settings.pso.upper)]
    if refined['best_cost'] < result['best_cost']:
        out.update({name: refined[name] for name in ('best_gains', 'best_cost', 'best_itse')})
    return out


def _confirm(tunings, evaluate, result, log) -> dict:
    """Measure the offline search's best candidates over DDS and keep the best there."""
    rows = sorted((row for tuning in tunings for row in tuning.best_candidates(CONFIRMED)),
                  key=lambda row: row[1])
    chosen = {}
    for gains, cost in rows:  # lowest first: each gains with its lowest cost
        chosen.setdefault(gains, cost)
    candidates = list(chosen.items())[:CONFIRMED]
    costs = evaluate([Job(f'confirm_{i}', gains) for i, (gains, _) in enumerate(candidates)])
    best = int(np.argmin(costs))
    differences = [abs(cost - offline) / max(abs(offline), 1e-300)
                   for (_, offline), cost in zip(candidates, costs)
                   if math.isfinite(cost) and math.isfinite(offline)]
    largest = max(differences, default=math.nan)
    log(f'confirmed over DDS: the {len(candidates)} best candidates of the offline search; '
        f'largest relative difference from their offline cost {largest:.2g}')
    itse = result['objective'] == 'itse'
    return {'best_gains': list(candidates[best][0]), 'best_cost': float(costs[best]),
            'best_itse': float(costs[best]) if itse else None,
            'confirmed': {'candidates': [{'gains': list(gains), 'offline_cost': offline,
                                          'cost': float(cost)}
                                         for (gains, offline), cost in zip(candidates, costs)],
                          'largest_relative_difference': float(largest)}}


def _measure(spinner, pool, settings, options, result, passive, designs, fits,
             measure) -> dict:
    """The best gains and the baselines on every training road: over DDS on a worker (the best
    ones recorded when ``record_best``), or offline with the offline backend. Returns the
    result's ``best_metrics``, ``baselines``, ``baseline_designs``, ``comparison`` and
    ``best_episode``."""
    specs, objective = settings.road_specs(), settings.objective
    roads = {spec.label: spec for spec in specs}
    measured = measure_designs(designs, roads, measure, 'baseline')
    best = (result['best_gains'], settings.episode.state_convention)
    out = {}
    if pool is not None and options.record_best:
        tuned = {}
        out['best_episode'] = record_best(spinner, pool, specs, passive, options, result, tuned)
    else:
        tuned = measure_designs({'tuned': best}, roads, measure, 'tuned_best')['tuned']
    comparison = compare(objective, tuned, measured, passive)
    comparison['on'] = 'training'
    if result['best_itse'] is None:
        result['best_itse'] = float(np.mean([m['itse'] for m in tuned.values()]))
    return {**out, 'best_metrics': tuned, 'baselines': measured,
            'baseline_designs': _described(designs, fits),
            'comparison': comparison,
            'measured_by': 'middleware' if pool is not None else 'offline'}


def _described(designs, fits) -> dict:
    """``{name: {gains, state_convention, parameters}}`` of each measured baseline (the fitted
    ones' parameters as fitted)."""
    return {name: {'gains': [float(k) for k in gains], 'state_convention': convention,
                   'parameters': design_parameters(name, fits)}
            for name, (gains, convention) in designs.items()}


def _validate(pool, settings, options, result, designs, measure, log) -> dict:
    """Tuned gains and baselines on the validation roads; the comparison there becomes the
    headline, the training one kept beside it."""
    roads = validation_roads(settings.road_specs(), options.validation_seeds)
    if not roads:
        log('validation: none of the tuning\'s roads has others of its kind (flat or a '
            'recorded road); nothing validated')
        return {}
    log(f'validation: {len(designs) + 1} designs on {len(roads)} roads the tuning never saw '
        f'({", ".join(roads)})')
    tuned = (result['best_gains'], settings.episode.state_convention)
    with recording_validation(pool, options) as bag:
        validation = validate(settings.objective, tuned, designs, roads, measure)
    comparison = validation.pop('comparison')
    validation['seeds'] = list(options.validation_seeds)
    if bag:
        validation['bag'] = bag
    return {'validation': validation,
            'comparison': {**comparison, 'on': 'validation',
                           'training': result['comparison']}}


def _expected(settings, designs, result, options) -> dict:
    """The PSD method's figures of the tuned gains and the baselines on the ideal car, on the
    tuning's ISO 8608 class and speed (``expected``), and the linear view's picture."""
    iso = [spec.road for spec in settings.road_specs() if spec.road.profile == 'iso8608']
    if not iso or not options.linear_plot:
        return {}
    road, vehicle = iso[0], settings.episode.vehicle
    band = (road.spatial_frequency_min, road.spatial_frequency_max)
    every = {'tuned': (result['best_gains'], settings.episode.state_convention), **designs}
    figures = {}
    for name, (gains, convention) in every.items():
        try:
            figures[name] = expected_ride(vehicle, gains, convention, road.iso_class,
                                          road.speed, band)
        except ValueError:  # unstable without the actuator's limit: no finite RMS
            figures[name] = None
    stable = {name: every[name] for name, value in figures.items() if value is not None}
    plot_linear_view(options.linear_plot, stable, vehicle)
    return {'expected': {'iso_class': road.iso_class, 'speed': float(road.speed),
                         'car': 'ideal (linear: no force limit, lag or lift-off)',
                         'designs': {name: value and {k: float(v) for k, v in value.items()}
                                     for name, value in figures.items()}},
            'linear_plot': options.linear_plot}


def _infeasible(objective, specs, result, output) -> str:
    """Why no candidate met the limits, naming them and how close the best came."""
    best = offline_episode_metrics(specs[0], result['best_gains']) \
        if modelled_offline(specs[0]) else {}
    broken = []
    if objective.travel_limit > 0:
        broken.append(f'travel_limit {objective.travel_limit:g} m (best: peak travel '
                      f'{best.get("travel_peak", math.nan):.4g} m)')
    if objective.force_limit > 0:
        broken.append(f'force_limit {objective.force_limit:g} N (best: peak force '
                      f'{best.get("force_peak", math.nan):.4g} N)')
    if objective.no_lift_off:
        broken.append(f'no_lift_off (best: the dynamic tyre load takes '
                      f'{100 * best.get("lift_off_ratio", math.nan):.0f} % of the static load)')
    return ('no candidate met the limits ' + '; '.join(broken) + ' on road '
            f'{specs[0].label}: loosen them or widen the search (the tuning, without '
            f'feasible gains, is in {output})')
