"""A tuning of qc_controller's law (``search_space: ride_weights``, ``pipeline.tune``'s
subject): each candidate sets ``law: preview_lq`` and its ``ride_weights`` on the controller,
which designs for the car and look-ahead the plant announces. Searched on the workers, or
offline first and the best confirmed over DDS; judged, as gains are, against every baseline
(the law baselines on the plant's numerics); the tuned law is left set on the first worker."""

import math

import numpy as np

from qc_tuner.baselines.preview_lq import PREVIEW_LQ
from qc_tuner.comparison import change_percent
from qc_tuner.dispatch import TunerError
from qc_tuner.objectives import within_limits
from qc_tuner.results import write_result
from qc_tuner.stages import DesignTuning
from qc_tuner.study import Job, refine

__all__ = ['CONFIRMED', 'TunedLaw']

CONFIRMED = 8
"""Candidates of an offline-first search measured over DDS, the lowest costs found."""


class TunedLaw(DesignTuning):
    """What is particular to tuning the preview LQ's ride_weights."""

    what = 'ride_weights of law preview_lq'

    def after_search(self, run, study, result) -> dict:
        out, studies = {}, [study]
        if run.options.refine_iterations:
            studies.append(refine(run.settings, run.search.evaluate, study,
                                  run.options.refine_iterations, run.log))
            refined = studies[1].result()
            out['refine'] = {name: refined[name] for name in ('best_parameters', 'best_cost',
                                                              'history', 'episodes_scored')}
            if refined['best_cost'] < result.best_cost:
                out.update({name: refined[name] for name in ('best_parameters', 'best_cost',
                                                             'best_itse')})
        if run.options.offline_first and run.pool is not None:
            out.update(_confirm(run, studies, result))
        return out

    def check_found(self, run, result) -> None:
        if not within_limits(result.best_cost, len(run.specs)):
            write_result(run.options.output, result.to_dict())
            raise TunerError(f'no ride_weights met the limits on the tuning\'s roads (best cost '
                             f'{result.best_cost:.6g}): loosen them or widen the bounds (the '
                             f'tuning is in {run.options.output})')

    def recorded_run(self, run, result):
        requests = {'controller': _design(run, result).parameters()}
        return lambda name, spec, announce=None: run.backend.measure(
            name, spec, announce=announce, requests=requests)

    def tuned_measure(self, run, result):
        if run.pool is not None:
            return self.recorded_run(run, result)
        design = _design(run, result)
        return lambda name, spec: run.backend.measure(name, spec, design, PREVIEW_LQ)

    def measured_by(self, run) -> str:
        return run.backend.name + ('' if run.pool is None else
                                   ' (the law baselines offline: the same to 1e-9)')

    def extras(self, run, result, fits, designs) -> dict:
        """The headline's comparison with the best design that does not see the road ahead;
        the tuned law left set on the first worker."""
        out = {}
        comparison = result.section('comparison')
        blind = {name: cost for name, cost in (comparison or {}).get('cost', {}).items()
                 if name not in ('tuned', 'preview_lq')}
        if blind:
            best = min(blind, key=blind.get)
            out['comparison'] = {**comparison, 'best_without_lookahead': best,
                                 'vs_best_without_lookahead_percent': change_percent(
                                     comparison['cost']['tuned'], blind[best])}
        if run.pool is not None:
            worker = run.pool.workers[0]
            worker.client.set_parameters('controller', _design(run, result).parameters(),
                                         run.options.answer_timeout)
            run.log(f'law preview_lq with the tuned ride_weights is set on worker set '
                    f'{worker.namespace or "/"}')
        return out

    def summary(self, result) -> list:
        weights = _weights(result)
        return [f'tuned ride_weights = [{", ".join(f"{w:.4g}" for w in weights)}] '
                f'(cost {result.best_cost:.6g})']


def _weights(result) -> list:
    return list(result.best_parameters['/controller:ride_weights'])


def _design(run, result):
    return run.settings.space.design(np.log10(_weights(result)))


def _confirm(run, studies, result) -> dict:
    """Measure the offline search's lowest-cost candidates over DDS and keep the best there."""
    space, spec = run.settings.space, run.settings.episode
    rows = []
    for study in studies:
        for sampler in study.samplers:
            positions, costs = sampler.elite
            rows.extend((tuple(float(v) for v in p), float(c))
                        for p, c in zip(positions, costs) if math.isfinite(c))
    chosen = {}
    for position, cost in sorted(rows, key=lambda row: row[1]):
        chosen.setdefault(position, cost)
    candidates = list(chosen.items())[:CONFIRMED]
    jobs = [Job(f'confirm_{i}', (), candidate.parameters) for i, candidate in enumerate(
        space.candidates(np.array([p for p, _ in candidates]), spec))]
    costs = run.backend.evaluate(jobs)
    best = int(np.argmin(costs))
    largest = max((abs(c - o) / max(abs(o), 1e-300) for (_, o), c in zip(candidates, costs)
                   if math.isfinite(c)), default=math.nan)
    run.log(f'confirmed over DDS: the {len(candidates)} best candidates of the offline search; '
            f'largest relative difference from their offline cost {largest:.2g}')
    return {'best_parameters': space.best_parameters(candidates[best][0]),
            'best_cost': float(costs[best]),
            'confirmed': {'candidates': [{'ride_weights': list(space.design(p).ride_weights),
                                          'offline_cost': o, 'cost': float(c)}
                                         for (p, o), c in zip(candidates, costs)],
                          'largest_relative_difference': float(largest)}}
