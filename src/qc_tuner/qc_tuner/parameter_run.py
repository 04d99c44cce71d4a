"""One tuner run of ``tune``: any double parameters of any nodes, tuned over DDS.

The swarm searches the ``tune`` entries (``qc_tuner.parameter_space``) on the workers, each
candidate set on its nodes in one request per node. The best is then re-run on each training
road (recorded, as the gains of a gains tuning are), and judged in the same run against what the
set did with its values at start and, where the offline backend models the car, against the
baselines an engineer fits (passive, the plain LQRs, and for ``ride`` skyhook and the comfort
LQR, fitted to the objective), on the training roads and on validation roads the tuning never
saw. Called by ``qc_tuner.tuner_node`` with its node, spinner and checked settings.
"""

from dataclasses import replace
import json
import math
import os
import time

from qc_tuner.comparison import change_percent, compare, format_change, verdict_lines
from qc_tuner.offline import modelled_offline
from qc_tuner.recording import record_best
from qc_tuner.results import software_versions, write_result
from qc_tuner.runners import evaluator, measurer
from qc_tuner.stages import describe_objective, designs_to_beat, fit_baselines, start_tuning
from qc_tuner.study import Job
from qc_tuner.validation import validation_roads
from qc_tuner.verdict import measure_designs, passive_metrics, validate
from qc_tuner.workers import TunerError, WorkerPool

__all__ = ['TUNED', 'resumed_settings', 'tune_parameters']

TUNED = 'tuned parameters'
"""What ``measure`` is given instead of gains for the tuned parameters."""


def tune_parameters(node, spinner, settings, options) -> int:
    log = node.get_logger().info
    started = time.monotonic()
    specs, objective = settings.road_specs(), settings.objective
    passive = {spec.label: passive_metrics(spec) for spec in specs}
    pool = WorkerPool(node, spinner, options.workers, specs[0], log,
                      options.answer_timeout, options.episode_timeout, objective,
                      options.score_from, options.controller, settings.parameter_space)
    pool.connect(options.connect_timeout)
    settings = _with_start(settings, options, pool.start_values, log)
    space = settings.parameter_space
    for path in (options.output, options.checkpoint):  # checked: they can be made
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    pool.use_road(specs[0], passive[specs[0].label])
    evaluate = evaluator(pool, specs, objective, passive)
    tuning = start_tuning(settings, options, evaluate, {}, log)
    _announce(settings, options, log)
    result = tuning.run()
    if not math.isfinite(result['best_cost']):
        write_result(options.output, result)
        refused = ', '.join(f'/{n} refused {c}' for n, c in sorted(pool.refusals.items()))
        raise TunerError(f'no candidate had a finite cost ({refused or "every episode diverged"}'
                         f'): widen or move the tune bounds; the tuning is in '
                         f'{options.output}')
    start_cost = float(evaluate([Job('start_values', (), space.requests_of(
        space.base_values()))])[0])
    result.update({'backend': 'middleware', 'search_backend': 'middleware',
                   'score_from': options.score_from, 'controller': options.controller,
                   'start_cost': start_cost, 'refused_candidates': dict(pool.refusals),
                   'vs_start_percent': change_percent(result['best_cost'], start_cost),
                   'versions': software_versions()})
    result.update(_measure(spinner, pool, settings, options, result, passive, log))
    for node_name, values in space.requests_of(result['best_values']).items():
        pool.workers[0].client.set_parameters(node_name, values, options.answer_timeout)
    log(f'the tuned values are set on worker set {pool.workers[0].namespace or "/"}')
    result['tuning_wall_time'] = round(time.monotonic() - started, 3)
    write_result(options.output, result)
    log(f"tuned {', '.join(f'{k} = {v}' for k, v in result['best_parameters'].items())}: "
        f"cost {result['best_cost']:.6g} against {start_cost:.6g} with the values at start "
        f"({format_change(result['vs_start_percent'])})")
    for line in verdict_lines(result) if 'comparison' in result else ():
        log(line)
    log(f'result in {options.output}; {time.monotonic() - started:.1f} s in all')
    return 0


def resumed_settings(settings, checkpoint: str):
    """``settings`` of a tune search with the values at start and the seed its checkpoint
    was made with (the set then holds a candidate's values); as they are if it has none."""
    if settings.parameter_space is None or not os.path.isfile(checkpoint):
        return settings
    try:
        with open(checkpoint, encoding='utf-8') as f:
            saved = json.load(f)['settings']
        start = {tuple(key.lstrip('/').split(':', 1)): value
                 for key, value in saved['tune_base'].items()}
        return replace(settings, parameter_space=settings.parameter_space.with_base(start),
                       seed_parameters=tuple(saved['seed_parameters']))
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return settings  # read_checkpoint names what is wrong with it


def _with_start(settings, options, start: dict, log):
    """``settings`` with the tuned parameters' values at start (``start``, read from the
    first worker), or, resuming, those its checkpoint was made with; without
    ``seed_parameters``, one particle starts from them where they are within the bounds, so
    that the tuning never ends worse than the set began."""
    settings = replace(settings, parameter_space=settings.parameter_space.with_base(start))
    if options.resume:
        settings = resumed_settings(settings, options.checkpoint)
    space = settings.parameter_space
    values = space.base_values()
    if not settings.seed_parameters and all(e.low <= v <= e.high
                                            for e, v in zip(space.entries, values)):
        log(f'one particle starts from the values at start, {values}')
        settings = replace(settings, seed_parameters=tuple(values))
    return settings


def _announce(settings, options, log) -> None:
    spec, pso = settings.episode, settings.pso
    log(f'tuning {", ".join(e.key for e in settings.parameter_space.entries)} by '
        f'{settings.describe_search()} x {len(settings.road_specs())} road(s), episodes of '
        f'{spec.steps} steps, objective {describe_objective(settings.objective, spec)}, '
        f'controller /{options.controller}, seed {pso.seed}, values at start '
        f'{settings.parameter_space.base_values()}')


def _measure(spinner, pool, settings, options, result, passive, log) -> dict:
    """The best re-run on every training road (recorded with ``record_best``), the gains it
    gave qc_controller, and the comparison with the baselines where they can be measured."""
    specs = settings.road_specs()
    run = measurer(pool, settings.parameter_space.requests_of(result['best_values']))

    tuned, out = {}, {}
    if options.record_best:
        out['best_episode'] = record_best(spinner, pool, specs, passive, options, result,
                                          tuned, run)
    else:
        tuned = {spec.label: run('tuned_best', spec) for spec in specs}
    out['best_metrics'] = tuned
    if result['best_itse'] is None:
        out['best_itse'] = sum(m['itse'] for m in tuned.values()) / len(tuned)
    if 'controller' in settings.parameter_space.nodes and options.controller == 'controller':
        gains = pool.workers[0].client.get_parameters('controller', ['gains'],
                                                      options.answer_timeout)['gains']
        out['best_gains'] = [float(k) for k in gains]
    if not modelled_offline(settings.episode):
        log('baselines: not measured (the offline backend does not model this car, and the '
            "set's controller is what is tuned)")
        return out
    fits = fit_baselines(settings, options, specs, passive, None, log)
    designs = designs_to_beat(settings, fits)
    offline = measurer(None)
    measured = measure_designs(designs, {s.label: s for s in specs}, offline, 'baseline')
    comparison = {**compare(settings.objective, tuned, measured, passive), 'on': 'training'}
    out.update({'baselines': measured, 'comparison': comparison,
                'measured_by': 'middleware (tuned), offline (baselines: the same to 1e-9)'})
    roads = validation_roads(specs, options.validation_seeds)
    if roads:
        log(f'validation: the tuned parameters and {len(designs)} designs on {len(roads)} '
            f'roads the tuning never saw ({", ".join(roads)})')

        def measure(name, spec, gains, convention):
            return run(name, spec) if gains == TUNED else offline(name, spec, gains, convention)
        validation = validate(settings.objective, (TUNED, settings.episode.state_convention),
                              designs, roads, measure)
        headline = validation.pop('comparison')
        out['validation'] = {**validation, 'seeds': list(options.validation_seeds)}
        out['comparison'] = {**headline, 'on': 'validation', 'training': comparison}
    return out

