"""Quasi-random search (scipy's scrambled Sobol sequence) as a tuner sampler: the floor every
other sampler must beat at the same budget.

Each batch is the next ``population`` points of a scrambled Sobol sequence over the box,
seeded with ``seed``; the known designs (``initial``) take the first rows of the first batch.
It learns nothing from the costs: it only keeps the best.
"""

import warnings

import numpy as np

from qc_tuner.samplers import Replayed

__all__ = ['QuasiRandom']


class QuasiRandom(Replayed):
    """Sobol points over the box (see the module docstring)."""

    name = 'random'

    @classmethod
    def describe(cls, settings) -> str:
        return 'quasi-random search (Sobol)'

    def _start(self):
        from scipy.stats import qmc

        self._engine = qmc.Sobol(self.settings.dimensions, scramble=True,
                                 seed=np.random.default_rng(self.settings.seed))

    def _propose(self):
        with warnings.catch_warnings():
            # Sobol's balance holds for powers of two; a batch of another size is still
            # low-discrepancy over the run, which is what the floor needs
            warnings.simplefilter('ignore')
            points = self._engine.random(self.settings.population)
        if self.iteration == 0:
            initial = self.unit_initial()
            points[:len(initial)] = initial
        return points

    def _learn(self, unit, costs):
        pass
