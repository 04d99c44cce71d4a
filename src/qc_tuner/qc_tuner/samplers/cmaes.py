"""CMA-ES (Hansen's covariance matrix adaptation, the ``cma`` package) as a tuner sampler.

pycma searches the unit box (its bounds [0, 1], the box's own bounds mapped onto it), with
``population`` points per generation. It starts at the first known design (``initial``, the
study's seeds: the best fitted baseline first) with a step of ``DESIGN_STEP``, or at the box's
centre with ``CENTRE_STEP``; every known design is injected into the first generation, so it is
evaluated and steers the first update. Costs reach pycma as ranks matter to it: a candidate
with no finite cost (a diverged episode, an unstable design) is ranked after every finite one,
the nearer to the best point so far the better, so that a search that strays into the box's
unstable part is pulled back. When pycma's own stopping rules say a generation has converged
before the budget is spent, it starts again from the best point with ``CENTRE_STEP`` (a local
restart; the budget stays ``population x iterations`` points).

Its normal samples come from a generator seeded with ``seed`` (pycma's ``randn`` option), not
from numpy's global one, so runs are independent and a resumed study replays them exactly.
"""

import warnings

import numpy as np

from qc_tuner.samplers import Replayed

__all__ = ['CENTRE_STEP', 'CmaEs', 'DESIGN_STEP']

CENTRE_STEP = 0.3
"""pycma's initial step sigma0 in the unit box, from its centre (or at a restart)."""
DESIGN_STEP = 0.1
"""sigma0 when the search starts at a known design: near it, not across the whole box."""


class CmaEs(Replayed):
    """CMA-ES over the box (see the module docstring)."""

    name = 'cmaes'

    @classmethod
    def problem(cls, settings) -> str:
        if settings.population < 2:
            return (f'sampler cmaes needs population >= 2 (its mean moves to the best half '
                    f'of each generation), not {settings.population}')
        return ''

    @classmethod
    def describe(cls, settings) -> str:
        return 'CMA-ES (pycma)'

    def _start(self):
        self._rng = np.random.default_rng(self.settings.seed)
        self._restarts = 0
        initial = self.unit_initial()
        if len(initial):
            self._es = self._strategy(initial[0], DESIGN_STEP)
            self._es.inject(list(initial), force=True)
        else:
            self._es = self._strategy(np.full(self.settings.dimensions, 0.5), CENTRE_STEP)

    def _strategy(self, mean, step):
        import cma

        options = {'bounds': [0.0, 1.0], 'popsize': self.settings.population,
                   'seed': np.nan,  # "do nothing" to numpy's global generator
                   'randn': lambda count, size: self._rng.standard_normal((count, size)),
                   'verbose': -9, 'verb_log': 0, 'verb_disp': 0, 'maxiter': np.inf}
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')  # pycma warns of a 1-D search; it still works
            return cma.CMAEvolutionStrategy(list(mean), step, options)

    def _propose(self):
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            return np.array(self._es.ask())

    def _learn(self, unit, costs):
        finite = np.isfinite(costs)
        ranked = costs.copy()
        if not finite.all():
            worst = costs[finite].max() if finite.any() else 0.0
            best = (self.best_position - self._lower) / (self._upper - self._lower)
            distance = np.linalg.norm(unit - best, axis=1)
            ranked[~finite] = worst + 1.0 + abs(worst) + distance[~finite]
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            self._es.tell(list(unit), [float(c) for c in ranked])
            stopped = bool(self._es.stop())
        if stopped and not self.done and np.isfinite(self.best_cost):
            self._restarts += 1
            best = (self.best_position - self._lower) / (self._upper - self._lower)
            self._es = self._strategy(best, CENTRE_STEP)

    @property
    def restarts(self) -> int:
        """How many times the search started again from its best point."""
        return self._restarts
