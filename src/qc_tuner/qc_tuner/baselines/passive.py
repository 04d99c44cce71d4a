"""The passive car: no force (K = 0)."""

from qc_tuner.baselines.base import Baseline

__all__ = ['Passive']


class Passive(Baseline):
    name = 'passive'
    state_convention = 'absolute'
    space = 'gains'

    def design(self, vehicle) -> list:
        return [0.0] * 4
