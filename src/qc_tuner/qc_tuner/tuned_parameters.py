"""A ``tune`` of any double parameters of any nodes over DDS (``pipeline.tune``'s subject
with ``tune``): the values at start read from the first worker (one particle starts there),
each candidate set on its nodes in one request per node, the best compared with the start and,
where the offline backend models the car, with the baselines an engineer fits (measured
offline: the same to 1e-9), then left set on the first worker."""

from dataclasses import replace
import json
import math
import os

from qc_tuner.backends import OfflineBackend
from qc_tuner.comparison import change_percent, format_change
from qc_tuner.dispatch import TunerError
from qc_tuner.offline import modelled_offline
from qc_tuner.results import write_result
from qc_tuner.stages import describe_objective, designs_to_beat, fit_baselines
from qc_tuner.study import Job

__all__ = ['TunedParameters', 'resumed_settings']


class TunedParameters:
    """What is particular to tuning the ``tune`` entries."""

    def values_at_start(self, run):
        """``run.settings`` with the tuned parameters' values at start (read from the first
        worker), or, resuming, those its checkpoint was made with; without
        ``seed_parameters``, one particle starts from them where they are within the bounds,
        so that the tuning never ends worse than the set began."""
        settings = run.settings
        settings = replace(settings, parameter_space=settings.parameter_space.with_base(
            run.pool.start_values))
        if run.options.resume:
            settings = resumed_settings(settings, run.options.checkpoint)
        space = settings.parameter_space
        values = space.base_values()
        if not settings.seed_parameters and all(e.low <= v <= e.high
                                                for e, v in zip(space.entries, values)):
            run.log(f'one particle starts from the values at start, {values}')
            settings = replace(settings, seed_parameters=tuple(values))
        return settings

    def fit_baselines(self, run) -> dict:
        if not modelled_offline(run.settings.episode):
            return {}
        return fit_baselines(run.settings, run.options, run.specs, run.passive, None, run.log)

    def describe(self, run) -> str:
        settings, spec = run.settings, run.settings.episode
        return (f'tuning {", ".join(e.key for e in settings.parameter_space.entries)} by '
                f'{settings.describe_search()} x {len(run.specs)} road(s), episodes of '
                f'{spec.steps} steps, objective '
                f'{describe_objective(settings.objective, spec)}, controller '
                f'/{run.options.controller}, seed {settings.pso.seed}, values at start '
                f'{settings.parameter_space.base_values()}')

    def after_search(self, run, study, result) -> dict:
        """The cost of the values at start, measured as the candidates were."""
        space = run.settings.parameter_space
        if not math.isfinite(result.best_cost):
            return {}  # check_found says why
        start_cost = float(run.backend.evaluate([Job('start_values', (), space.requests_of(
            space.base_values()))])[0])
        return {'controller': run.options.controller, 'start_cost': start_cost,
                'refused_candidates': dict(run.pool.refusals),
                'vs_start_percent': change_percent(result.best_cost, start_cost)}

    def check_found(self, run, result) -> None:
        if not math.isfinite(result.best_cost):
            write_result(run.options.output, result.to_dict())
            refused = ', '.join(f'/{n} refused {c}'
                                for n, c in sorted(run.pool.refusals.items()))
            raise TunerError(f'no candidate had a finite cost ('
                             f'{refused or "every episode diverged"}): widen or move the '
                             f'tune bounds; the tuning is in {run.options.output}')

    def designs_to_beat(self, run, fits) -> dict:
        if not modelled_offline(run.settings.episode):
            run.log('baselines: not measured (the offline backend does not model this car, '
                    "and the set's controller is what is tuned)")
            return {}
        return designs_to_beat(run.settings, fits)

    def recorded_run(self, run, result):
        requests = run.settings.parameter_space.requests_of(result.record['best_values'])
        return lambda name, spec, announce=None: run.backend.measure(
            name, spec, announce=announce, requests=requests)

    def tuned_measure(self, run, result):
        return self.recorded_run(run, result)

    def baseline_measure(self, run):
        return OfflineBackend(run.specs, run.settings.objective, run.passive).measure

    def after_training(self, run, result) -> dict:
        """The gains the tuned values gave qc_controller, when it is the set's controller."""
        if 'controller' not in run.settings.parameter_space.nodes or \
                run.options.controller != 'controller':
            return {}
        gains = run.pool.workers[0].client.get_parameters(
            'controller', ['gains'], run.options.answer_timeout)['gains']
        return {'best_gains': [float(k) for k in gains]}

    def measured_by(self, run) -> str:
        return 'middleware (tuned), offline (baselines: the same to 1e-9)'

    def extras(self, run, result, fits, designs) -> dict:
        """The tuned values left set on the first worker."""
        pool = run.pool
        for node_name, values in run.settings.parameter_space.requests_of(
                result.record['best_values']).items():
            pool.workers[0].client.set_parameters(node_name, values, run.options.answer_timeout)
        run.log(f'the tuned values are set on worker set {pool.workers[0].namespace or "/"}')
        return {}

    def summary(self, result) -> list:
        parameters = ', '.join(f'{k} = {v}' for k, v in result.best_parameters.items())
        start = result.section('start_cost')
        return [f"tuned {parameters}: cost {result.best_cost:.6g} against {start:.6g} with "
                f"the values at start ({format_change(result.section('vs_start_percent'))})"]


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
