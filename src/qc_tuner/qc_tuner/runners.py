"""How a tuner run's episodes are run: a batch scored (``evaluate``), one measured
(``measure``), offline or on the workers; and the refinement, a second swarm around the first
one's best."""

from dataclasses import replace
import itertools

import numpy as np

from qc_tuner.offline import offline_costs, offline_metrics
from qc_tuner.study import Study

__all__ = ['REFINE_SPAN', 'evaluator', 'first', 'measurer', 'refine']

REFINE_SPAN = 0.01
"""The refinement's box: the best position +- max(|position|, this share of the range)."""


def evaluator(pool, specs, objective, passive):
    """``evaluate(jobs)``: each job's cost, the mean over the roads, offline (``pool`` None)
    or on the pool's workers."""
    if pool is None:
        def evaluate(jobs):
            gains = [job.gains for job in jobs]
            return np.mean([offline_costs(spec, objective, gains, passive[spec.road.profile])
                            for spec in specs], axis=0)
        return evaluate

    def evaluate(jobs):
        pool.objective = objective
        costs = []
        for spec in specs:
            if len(specs) > 1 or pool.spec is not spec:
                pool.use_road(spec, passive[spec.road.profile])
            costs.append(pool.evaluate(jobs))
        return np.mean(costs, axis=0)
    return evaluate


def measurer(pool, requests=None):
    """``measure(name, spec, gains, convention, announce=None)``: one episode's metrics, on
    the pool's first worker, or offline without a pool; with ``requests`` (a ``tune``
    candidate's ``{node: {parameter: value}}``), those parameters set instead of gains."""
    if pool is None:
        def measure(name, spec, gains, convention):
            return first(offline_metrics(replace(spec, state_convention=convention), [gains]))
        return measure
    counter = itertools.count()

    def measure(name, spec, gains=None, convention=None, announce=None):
        if pool.spec is not spec:
            pool.use_road(spec, None)  # no evaluation scores against it: measure only
        # a name used once (the plant keeps the last status of each on a latched topic)
        name = f'{name}#{next(counter)}'
        if requests is not None:
            return pool.measure_parameters(name, requests, announce)
        return pool.measure(name, gains, convention, announce)
    return measure


def refine(settings, evaluate, tuning, iterations, log) -> Study:
    """A second search (the same sampler) in a box around the first one's best
    (``REFINE_SPAN``), seeded with it: the first searches the whole space, this one the
    neighbourhood it found."""
    best = min(tuning.samplers, key=lambda sampler: sampler.best_cost).best_position
    lower, upper = np.array(settings.pso.lower), np.array(settings.pso.upper)
    span = np.maximum(np.abs(best), REFINE_SPAN * (upper - lower))
    box = (tuple(np.maximum(lower, best - span)), tuple(np.minimum(upper, best + span)))
    refined = replace(settings, runs=1, pso=replace(settings.pso, iterations=iterations,
                                                      lower=box[0], upper=box[1]))
    log(f'refining around the best: {iterations} iterations in '
        f'[{", ".join(f"{v:.4g}" for v in box[0])}] .. '
        f'[{", ".join(f"{v:.4g}" for v in box[1])}]')
    refinement = Study(refined, evaluate, log, initial=[list(best)])
    refinement.run()
    return refinement


def first(metrics: dict) -> dict:
    """One episode's metrics out of ``offline_metrics``'s arrays."""
    return {name: float(values[0]) for name, values in metrics.items() if name != 'diverged'}
