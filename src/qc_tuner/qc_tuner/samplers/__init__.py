"""The tuner's samplers: each proposes batches of points in a box and learns from their costs
(ask/tell); the study owns the loop, the evaluation and the record (ROS-free).

A sampler is one module here and one line in ``SAMPLERS``. It is built from the search's
settings (``PsoSettings``: the box ``lower``..``upper``, the batch size ``population``, the
number of batches ``iterations`` and the ``seed``; the PSO reads its own coefficients there
too) and the known designs to evaluate first (``initial``), and provides:

- ``done``, ``iteration`` (batches told), ``ask()`` -> ``(population, d)`` points inside the
  box, ``tell(costs)`` (one per point, in order; a non-finite cost counts as +inf);
- ``best_position``, ``best_cost``, ``history`` (the best cost after each batch),
  ``evaluations``, ``elite`` (``(positions, costs)``: the points it keeps as its best);
- ``state_dict()`` (plain JSON values) and the class method ``from_state_dict(state)``, which
  continues exactly where it stopped (ValueError naming what is wrong if ``state`` is not one);
- the class methods ``problem(settings)``: why it cannot search with ``settings`` ('' if it
  can), answered without importing its library, so that a refusal stays quick; and
  ``describe(settings)``: its name in the tuner's log.

Every sampler gets the same budget, ``population x iterations`` points per run, so samplers
compare at equal cost (``bench/samplers.py``). ``Replayed`` is the base of the samplers whose
whole state is their seed and the costs told: they resume by replaying those.
"""

from dataclasses import asdict, replace
import importlib
import math

import numpy as np

from qc_model.choices import not_allowed

__all__ = ['SAMPLERS', 'Replayed', 'checked_initial', 'plain_cost', 'sampler_class',
           'settings_from_dict']

SAMPLERS = {
    'pso': ('qc_tuner.samplers.pso', 'ParticleSwarm'),
    'cmaes': ('qc_tuner.samplers.cmaes', 'CmaEs'),
    'random': ('qc_tuner.samplers.quasi_random', 'QuasiRandom'),
}
"""The tuner's ``sampler`` choices: name -> (module, class), imported when first used."""


def sampler_class(name: str):
    """The sampler class of ``name`` (ValueError listing the choices)."""
    if name not in SAMPLERS:
        raise ValueError(not_allowed('sampler', name, tuple(SAMPLERS)))
    module, attribute = SAMPLERS[name]
    return getattr(importlib.import_module(module), attribute)


def plain_cost(value) -> object:
    """A cost as JSON holds it: a float, or 'inf' / '-inf'."""
    return float(value) if math.isfinite(value) else ('inf' if value > 0 else '-inf')


def settings_from_dict(raw) -> object:
    """The ``PsoSettings`` that ``settings_to_dict`` saved (ValueError, TypeError if not)."""
    from qc_tuner.samplers.pso import PsoSettings

    raw = dict(raw)
    raw['lower'], raw['upper'] = tuple(raw['lower']), tuple(raw['upper'])
    return replace(PsoSettings(), **raw)


def checked_initial(initial, settings) -> np.ndarray:
    """Known designs ``(k, d)``, at most one batch of finite rows, clipped into the box."""
    d = settings.dimensions
    initial = np.asarray(initial, dtype=float).reshape(-1, d)
    if len(initial) > settings.population or not np.isfinite(initial).all():
        raise ValueError(f'initial positions {initial.tolist()} must be at most '
                         f'{settings.population} finite rows of {d}')
    return np.clip(initial, settings.lower, settings.upper)


class Replayed:
    """A sampler whose state is its settings, its initial points and the costs told; it works
    in the unit box (``_propose() -> (population, d)`` in [0, 1], ``_learn(unit, costs)``) and
    keeps as ``elite`` the ``population`` lowest distinct points told."""

    name = ''

    def __init__(self, settings, initial=(), _told=()):
        reason = self.problem(settings)
        if reason:
            raise ValueError(reason)
        self.settings = settings
        self._lower, self._upper = np.array(settings.lower), np.array(settings.upper)
        self._initial = checked_initial(initial, settings)
        self._asked, self._told = None, []
        self.best_position, self.best_cost = self._lower.copy(), math.inf
        self._history, self._points, self._costs = [], [], []
        self._start()
        for costs in _told:  # resume: the same seed and costs lead to the same state
            self.ask()
            self.tell(costs)

    @classmethod
    def problem(cls, settings) -> str:
        return ''

    @property
    def done(self) -> bool:
        return len(self._told) >= self.settings.iterations

    @property
    def iteration(self) -> int:
        return len(self._told)

    @property
    def evaluations(self) -> int:
        return len(self._costs)

    @property
    def history(self) -> list:
        return list(self._history)

    def unit_initial(self) -> np.ndarray:
        return (self._initial - self._lower) / (self._upper - self._lower)

    def ask(self) -> np.ndarray:
        if self.done:
            raise RuntimeError(f'the {self.name} sampler has done its '
                               f'{self.settings.iterations} iterations')
        if self._asked is None:
            self._asked = np.clip(np.asarray(self._propose(), dtype=float), 0.0, 1.0)
        return self._lower + self._asked * (self._upper - self._lower)

    def tell(self, costs) -> None:
        positions = self.ask()
        costs = np.asarray(costs, dtype=float).reshape(-1)
        if costs.shape != (len(positions),):
            raise ValueError(f'expected {len(positions)} costs, got {costs.size}')
        costs = np.where(np.isfinite(costs), costs, np.inf)
        best = int(np.argmin(costs))
        if costs[best] < self.best_cost:
            self.best_cost, self.best_position = float(costs[best]), positions[best].copy()
        self._history.append(self.best_cost)
        self._points.extend(map(tuple, positions))
        self._costs.extend(costs)
        self._told.append([plain_cost(c) for c in costs])
        unit, self._asked = self._asked, None
        self._learn(unit, costs)

    @property
    def elite(self) -> tuple:
        chosen = {}
        for i in np.argsort(self._costs, kind='stable'):
            chosen.setdefault(self._points[i], self._costs[i])
            if len(chosen) == self.settings.population:
                break
        positions = np.array(list(chosen), dtype=float).reshape(-1, self.settings.dimensions)
        return positions, np.array(list(chosen.values()), dtype=float)

    def state_dict(self) -> dict:
        return {'sampler': self.name, 'settings': asdict(self.settings),
                'initial': self._initial.tolist(), 'told': [list(c) for c in self._told]}

    @classmethod
    def from_state_dict(cls, state: dict):
        try:
            if state['sampler'] != cls.name:
                raise ValueError(f'it is a {state["sampler"]!r} state, not {cls.name!r}')
            settings = settings_from_dict(state['settings'])
            told = [[float(c) for c in batch] for batch in state['told']]
            if len(told) > settings.iterations:
                raise ValueError(f'it told {len(told)} batches, more than the '
                                 f'{settings.iterations} iterations')
            if any(math.isnan(c) for batch in told for c in batch):
                raise ValueError('a cost is NaN (a cost is a number, or inf)')
            return cls(settings, state['initial'], told)
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise ValueError(f'not a saved {cls.name} state: {type(exc).__name__} {exc}') \
                from None

    def _start(self) -> None:
        raise NotImplementedError

    def _propose(self) -> np.ndarray:
        raise NotImplementedError

    def _learn(self, unit, costs) -> None:
        raise NotImplementedError
