"""How a tuner run's episodes are run: a batch scored (``evaluate``), one measured
(``measure``), offline or on the workers."""

from dataclasses import replace
import itertools

import numpy as np

from qc_tuner.offline import offline_costs, offline_episode_metrics

__all__ = ['evaluator', 'measurer']

def evaluator(pool, specs, objective, passive):
    """``evaluate(jobs)``: each job's cost on every car and road of ``specs``
    (``Objective.combined``), offline (``pool`` None) or on the pool's workers; ``passive``:
    ``{label: metrics}``."""
    if pool is None:
        def evaluate(jobs):
            gains = [job.gains for job in jobs]
            return objective.combined({spec.label: offline_costs(
                spec, objective, gains, passive[spec.label]) for spec in specs})
        return evaluate

    def evaluate(jobs):
        pool.objective = objective
        costs = {}
        for spec in specs:
            if len(specs) > 1 or pool.spec is not spec:
                pool.use_road(spec, passive[spec.label])
            costs[spec.label] = np.asarray(pool.evaluate(jobs), dtype=float)
        return objective.combined(costs)
    return evaluate


def measurer(pool, requests=None):
    """``measure(name, spec, gains, convention, announce=None)``: one episode's metrics, on
    the pool's first worker, or offline without a pool; with ``requests`` (a ``tune``
    candidate's ``{node: {parameter: value}}``), those parameters set instead of gains."""
    if pool is None:
        def measure(name, spec, gains, convention):
            return offline_episode_metrics(replace(spec, state_convention=convention), gains)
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
