"""One tuner run, start to end, of gains or of node parameters: connect → values at start →
fit the baselines → study → (refine, confirm) → measure and record on the training roads →
validate on roads the tuning never saw → extras → result file and report.

Each stage takes the ``Run`` and the ``TuningResult`` so far and returns its section. What
differs between tuning qc_controller's gains and tuning any nodes' parameters (``tune``) is
the run's ``subject`` (``tuned_gains.TunedGains``, ``tuned_parameters.TunedParameters``).
Called by ``qc_tuner.tuner_node`` with its node, spinner and checked settings.
"""

from dataclasses import dataclass
import math
import os
import time

from qc_tuner.backends import Backend, OfflineBackend, backend_for
from qc_tuner.comparison import compare, verdict_lines
from qc_tuner.offline import passive_metrics
from qc_tuner.recording import record_best, recording_validation
from qc_tuner.results import software_versions, write_result
from qc_tuner.run_options import RunOptions
from qc_tuner.stages import described_designs, start_tuning
from qc_tuner.study import TuningSettings
from qc_tuner.tuning_result import TuningResult
from qc_tuner.validation import validation_roads
from qc_tuner.verdict import measure_designs, validate
from qc_tuner.workers import WorkerPool

__all__ = ['Run', 'TUNED', 'tune']

TUNED = 'tuned'
"""What ``validate`` is given for the tuned design: its episodes are the subject's to run."""


@dataclass
class Run:
    """A tuning under way: what it tunes, where its episodes run, and how it logs."""

    node: object
    spinner: object
    settings: TuningSettings
    options: RunOptions
    subject: object
    log: object
    specs: list                 # every car x road it is scored on
    passive: dict               # {label: the passive car's metrics}
    pool: WorkerPool = None     # None with the offline backend
    backend: Backend = None     # where it measures
    search: Backend = None      # where it searches (offline with offline_first)
    validation: dict = None     # {label: (EpisodeSpec, passive metrics)} once validated


def tune(node, spinner, settings, options, subject) -> int:
    """Run the tuning of ``subject`` (what is tuned) start to end; 0 once its result is
    written (``TunerError`` when it cannot go on)."""
    started = time.monotonic()
    run = connect(node, spinner, settings, options, subject)
    fits = subject.fit_baselines(run)
    study = start_tuning(run.settings, options, run.search.evaluate, fits, run.log)
    run.log(subject.describe(run))
    result = TuningResult.of_study(study.run())
    result.add(subject.after_search(run, study, result))
    result.add(_run_facts(run, result))
    subject.check_found(run, result)
    designs = subject.designs_to_beat(run, fits)
    result.add(measure_training(run, result, designs, fits))
    result.add(_remeasured(run, result))
    if designs:
        result.add(validate_elsewhere(run, result, designs))
    result.add(subject.extras(run, result, fits, designs))
    result.add({'tuning_wall_time': round(time.monotonic() - started, 3)})
    write_result(options.output, result.to_dict())
    for line in subject.summary(result) + (
            verdict_lines(result.to_dict()) if result.section('comparison') else []):
        run.log(line)
    run.log(f'result in {options.output}; {time.monotonic() - started:.1f} s in all')
    return 0


def connect(node, spinner, settings, options, subject) -> Run:
    """The run's workers connected and set up (none with the offline backend), the tuning's
    values at start read, its backends made."""
    log = node.get_logger().info
    specs = settings.road_specs()
    # the ride objective's normaliser, the same number for both backends (offline is exact)
    passive = {spec.label: passive_metrics(spec) for spec in specs}
    pool = None
    if options.backend != 'offline':
        pool = WorkerPool(node, spinner, options.workers, specs[0], log,
                          options.answer_timeout, options.episode_timeout, settings.objective,
                          options.score_from, options.controller, settings.parameter_space)
        pool.connect(options.connect_timeout)
    run = Run(node, spinner, settings, options, subject, log, specs, passive, pool)
    run.settings = subject.values_at_start(run)
    for path in (options.output, options.checkpoint):  # checked: they can be made
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    if pool is not None:
        pool.use_road(specs[0], passive[specs[0].label])
    run.backend = backend_for(pool, specs, settings.objective, passive)
    run.search = OfflineBackend(specs, settings.objective, passive) \
        if options.offline_first else run.backend
    return run


def _run_facts(run, result) -> dict:
    """Where the tuning ran: its backends, the software, and the workers it used."""
    facts = {'backend': run.options.backend, 'search_backend': run.search.name}
    pool = run.pool
    if pool is not None:
        facts['score_from'] = run.options.score_from
        facts['workers'] = {'used': [w.namespace or '/' for w in pool.workers] + [
            d.split(':', 1)[0] for d in pool.dropped], 'dropped': pool.dropped,
            'episodes_rerun': pool.reruns}
        for episode in result.record['episodes']:
            episode['worker'] = pool.assignments.get(episode['name'])
    facts['versions'] = software_versions()
    return facts


def measure_training(run, result, designs, fits) -> dict:
    """The best re-run on every training road (on a worker and recorded with ``record_best``)
    and the baselines beside it: the result's ``best_metrics``, ``baselines``,
    ``baseline_designs``, ``comparison``, ``measured_by`` and ``best_episode``."""
    subject, specs = run.subject, run.specs
    tuned, out = {}, {}
    if run.pool is not None and run.options.record_best:
        out['best_episode'] = record_best(run.spinner, run.pool, specs, run.passive,
                                          run.options, result, tuned,
                                          subject.recorded_run(run, result))
    else:
        measure = subject.tuned_measure(run, result)
        tuned = {spec.label: measure(f'tuned_best_{spec.label}', spec) for spec in specs}
    out['best_metrics'] = tuned
    if result.best_itse is None:
        out['best_itse'] = float(sum(m['itse'] for m in tuned.values()) / len(tuned))
    out.update(subject.after_training(run, result))
    if designs:
        measured = measure_designs(designs, {spec.label: spec for spec in specs},
                                   subject.baseline_measure(run), 'baseline')
        out.update({'baselines': measured,
                    'baseline_designs': described_designs(designs, fits),
                    'comparison': {**compare(run.settings.objective, tuned, measured,
                                             run.passive), 'on': 'training'}})
    out['measured_by'] = subject.measured_by(run)
    return out


def _remeasured(run, result) -> dict:
    """Whether the best, run again on every training road, costs what the search scored
    it: it does to 1e-9 (the episodes are exact) unless something changed the set meanwhile.
    If not, said in the log and kept in the result (``best_remeasured_cost``)."""
    objective, tuned = run.settings.objective, result.section('best_metrics') or {}
    if not tuned or not math.isfinite(result.best_cost):
        return {}
    again = float(objective.combined({label: objective.cost(metrics, run.passive[label])
                                      for label, metrics in tuned.items()}))
    if math.isclose(again, result.best_cost, rel_tol=1e-6, abs_tol=1e-12):
        return {}
    run.node.get_logger().warning(
        f'the best, run again, costs {again:.6g}, not the {result.best_cost:.6g} the search '
        'scored it: something changed the worker set during the tuning (another client '
        'setting its parameters?); the result keeps both')
    return {'best_remeasured_cost': again}


def validate_elsewhere(run, result, designs) -> dict:
    """The tuned design and the baselines on the validation roads; the comparison there
    becomes the headline, the training one kept beside it."""
    roads = validation_roads(run.specs, run.options.validation_seeds)
    if not roads:
        run.log('validation: none of the tuning\'s roads has others of its kind (flat or a '
                'recorded road); nothing validated')
        return {}
    run.log(f'validation: {len(designs) + 1} designs on {len(roads)} roads the tuning never '
            f'saw ({", ".join(roads)})')
    tuned, baseline = run.subject.tuned_measure(run, result), run.subject.baseline_measure(run)

    def measure(name, spec, gains, convention):
        return tuned(name, spec) if gains is TUNED else baseline(name, spec, gains, convention)
    passive = {label: passive_metrics(spec) for label, spec in roads.items()}
    run.validation = {label: (spec, passive[label]) for label, spec in roads.items()}
    training = result.section('comparison')
    # the best to beat there is one that kept the limits on the roads it was fitted on
    eligible = None if training is None else [
        name for name, within in training['within_limits'].items() if within]
    with recording_validation(run.pool, run.options) as bag:
        validation = validate(run.settings.objective,
                              (TUNED, run.settings.episode.state_convention), designs, roads,
                              measure, passive, eligible)
    comparison = validation.pop('comparison')
    validation['seeds'] = list(run.options.validation_seeds)
    if bag:
        validation['bag'] = bag
    return {'validation': validation,
            'comparison': {**comparison, 'on': 'validation',
                           'training': result.section('comparison')}}
