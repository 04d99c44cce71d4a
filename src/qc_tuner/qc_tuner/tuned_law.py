"""A tuning of qc_controller's law (``search_space: ride_weights``, ``pipeline.tune``'s
subject): each candidate sets ``law: preview_lq`` and its ``ride_weights`` on the controller,
which designs for the car and look-ahead the plant announces. Searched on the workers, or
offline first and the best confirmed over DDS; judged, as gains are, against every baseline
(the law baselines on the plant's numerics); the tuned law is left set on the first worker."""


import numpy as np

from qc_tuner.baselines.preview_lq import PREVIEW_LQ
from qc_tuner.comparison import change_percent
from qc_tuner.dispatch import TunerError
from qc_tuner.objectives import within_limits
from qc_tuner.results import write_result
from qc_tuner.stages import DesignTuning, confirm_over_dds
from qc_tuner.study import Job, refine

__all__ = ['TunedLaw']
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
            out.update(_mpc_beside(run, result))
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
    rows = [(tuple(float(v) for v in p), float(c)) for study in studies
            for sampler in study.samplers for p, c in zip(*sampler.elite)]

    def evaluate(positions):
        return run.backend.evaluate([Job(f'confirm_{i}', (), candidate.parameters)
                                     for i, candidate in enumerate(space.candidates(
                                         np.array(positions), spec))])
    candidates, costs, best, largest = confirm_over_dds(rows, evaluate, run.log)
    return {'best_parameters': space.best_parameters(candidates[best][0]),
            'best_cost': float(costs[best]),
            'confirmed': {'candidates': [{'ride_weights': list(space.design(p).ride_weights),
                                          'offline_cost': o, 'cost': float(c)}
                                         for (p, o), c in zip(candidates, costs)],
                          'largest_relative_difference': largest}}


def mpc_parameters(run, result) -> dict:
    """The MPC of the tuned ride_weights: over the look-ahead the car shows (the controller's
    default horizon without one), within the objective's travel limit (its default without)."""
    from qc_controller.preview_feedback import DEFAULT_MPC_HORIZON, DEFAULT_MPC_TRAVEL_LIMIT

    spec = run.settings.episode
    steps = round(spec.realistic.lookahead_time / spec.dt)
    return {'law': 'mpc', 'ride_weights': _weights(result),
            'mpc_horizon': steps or DEFAULT_MPC_HORIZON,
            'mpc_travel_limit': run.settings.objective.travel_limit or DEFAULT_MPC_TRAVEL_LIMIT}


def _mpc_beside(run, result) -> dict:
    """``mpc``: the MPC with the tuned weights, over DDS, on the roads the headline judges
    (the validation roads, else the tuning's) against the tuned preview LQ."""
    objective, comparison = run.settings.objective, result.section('comparison') or {}
    roads = run.validation if comparison.get('on') == 'validation' and run.validation else {
        spec.label: (spec, run.passive[spec.label]) for spec in run.specs}
    requests = {'controller': mpc_parameters(run, result)}
    run.log(f'mpc with the tuned ride_weights (horizon {requests["controller"]["mpc_horizon"]} '
            f'steps, travel limit {requests["controller"]["mpc_travel_limit"]:g} m) on '
            f'{len(roads)} roads')
    metrics = {label: run.backend.measure(f'mpc_{label}', spec, requests=requests)
               for label, (spec, _) in roads.items()}
    passive = {label: normaliser for label, (_, normaliser) in roads.items()}
    cost = float(objective.combined({label: objective.raw_cost(m, passive[label])
                                     for label, m in metrics.items()}))
    tuned = comparison.get('cost', {}).get('tuned')
    return {'mpc': {'parameters': requests['controller'], 'on': comparison.get('on', 'training'),
                    'cost': cost,
                    'vs_tuned_percent': None if tuned is None else change_percent(cost, tuned),
                    'travel_peak': max(m['travel_peak'] for m in metrics.values()),
                    'broken_limits': sorted({limit for m in metrics.values()
                                             for limit in objective.broken_limits(m)}),
                    'metrics': metrics}}
