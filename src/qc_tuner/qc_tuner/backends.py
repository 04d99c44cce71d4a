"""Where a tuning's episodes run: the ``Backend`` protocol and its two kinds, ``offline``
(the ROS-free model, ``qc_tuner.offline``) and ``middleware`` (the worker sets over DDS,
``qc_tuner.workers``). The study, the fits, the validation and the Pareto sweep see only
``evaluate`` and ``measure``."""

import itertools
from typing import Protocol

import numpy as np

from qc_tuner.baselines.passive import is_plain_car
from qc_tuner.baselines.preview_lq import PREVIEW_LQ, is_law, law_design_of
from qc_tuner.offline import design_metrics, offline_design_cost

__all__ = ['Backend', 'MiddlewareBackend', 'OfflineBackend', 'backend_for']


class Backend(Protocol):
    """Runs a tuning's episodes on ``specs`` (every car x road), scored by ``objective``."""

    name: str

    def evaluate(self, jobs) -> np.ndarray:
        """Each job's (``study.Job``) cost on every car and road (``Objective.combined``)."""

    def measure(self, name, spec, gains, convention) -> dict:
        """One episode ``name`` of ``gains`` on ``spec``: its metrics
        (``objectives.episode_metrics``)."""

    def with_objective(self, objective) -> 'Backend':
        """The same backend scoring by ``objective`` (a Pareto sweep's weighting)."""


class OfflineBackend:
    """Episodes computed offline (exact for the cars ``offline.modelled_offline`` accepts);
    ``passive``: ``{label: metrics}``, the ride objective's normaliser."""

    name = 'offline'

    def __init__(self, specs, objective, passive: dict):
        self.specs, self.objective, self.passive = specs, objective, passive

    def evaluate(self, jobs) -> np.ndarray:
        convention = self.specs[0].state_convention
        designs = [(job.gains, convention) if law_design_of(job.parameters) is None
                   else (law_design_of(job.parameters), PREVIEW_LQ) for job in jobs]
        if any(job.parameters is not None and design[1] != PREVIEW_LQ
               for job, design in zip(jobs, designs)):
            raise ValueError('the offline backend sets gains or a law of qc_controller, not '
                             'node parameters (tune)')
        return offline_design_cost(self.specs, self.objective, self.passive)(designs)

    def measure(self, name, spec, gains, convention) -> dict:
        """``Backend.measure``; ``gains`` may be a law design
        (``qc_tuner.baselines.preview_lq``)."""
        return design_metrics(spec, gains, convention)

    def with_objective(self, objective) -> 'OfflineBackend':
        return OfflineBackend(self.specs, objective, self.passive)


class MiddlewareBackend:
    """Episodes run on the worker sets of ``pool`` (a ``workers.WorkerPool``): a batch spread
    over them, a measured episode on the first one left."""

    name = 'middleware'

    def __init__(self, pool, specs, objective, passive: dict, count=None):
        self.pool, self.specs, self.objective, self.passive = pool, specs, objective, passive
        self._count = count or itertools.count()  # shared by its ``with_objective`` copies

    def evaluate(self, jobs) -> np.ndarray:
        self.pool.objective = self.objective
        costs = {}
        for spec in self.specs:
            if len(self.specs) > 1 or self.pool.spec is not spec:
                self.pool.use_road(spec, self.passive[spec.label])
            costs[spec.label] = np.asarray(self.pool.evaluate(jobs), dtype=float)
        return self.objective.combined(costs)

    def measure(self, name, spec, gains=None, convention=None, announce=None,
                requests=None) -> dict:
        """``Backend.measure``; ``announce(client)`` is called just before the start; with
        ``requests`` (a ``tune`` candidate's ``{node: {parameter: value}}``), those are set
        instead of gains."""
        if self.pool.spec is not spec:
            self.pool.use_road(spec, None)  # no evaluation scores against it: measure only
        # a name used once (the plant keeps the last status of each on a latched topic)
        name = f'{name}#{next(self._count)}'
        if requests is None and (is_law(convention) or is_plain_car(gains)):
            # a law baseline, on the plant's numerics (the same to 1e-9 as over DDS,
            # tests/test_preview_dds.py): a blind one sees less than the plant shows; and
            # the plain car beside a semi-active one, which its set does not run
            return design_metrics(spec, gains, convention)
        if requests is not None:
            return self.pool.measure_parameters(name, requests, announce)
        return self.pool.measure(name, gains, convention, announce)

    def with_objective(self, objective) -> 'MiddlewareBackend':
        return MiddlewareBackend(self.pool, self.specs, objective, self.passive, self._count)


def backend_for(pool, specs, objective, passive) -> Backend:
    """The middleware backend on ``pool``, or the offline one without a pool."""
    if pool is None:
        return OfflineBackend(specs, objective, passive)
    return MiddlewareBackend(pool, specs, objective, passive)
