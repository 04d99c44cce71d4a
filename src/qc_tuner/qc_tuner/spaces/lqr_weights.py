"""LQR weights: a position is [log10 q1, ..., log10 q4, log10 r]; K = lqr(A, B, diag(q), r)
by python-control on the episode's car in its state convention, so every candidate
stabilises the model and the search spans decades in a smooth, bounded box."""

import numpy as np

from qc_tuner.baselines.plain_lqr import DESIGN_Q, DESIGN_R
from qc_tuner.spaces.base import SearchSpace, designed_gains

__all__ = ['LqrWeightsSpace', 'lqr_design_position']

LQR_WEIGHT_LOWER = (-2.0, -2.0, -2.0, -2.0, -10.0)
LQR_WEIGHT_UPPER = (8.0, 8.0, 8.0, 8.0, -2.0)


def lqr_design_position(q: float, r: float) -> list:
    """The position of the design Q = q I, R = r."""
    return [float(np.log10(q))] * 4 + [float(np.log10(r))]


class LqrWeightsSpace(SearchSpace):
    name = 'lqr_weights'
    dimensions = 5
    seeds = ('lqr',)

    def default_bounds(self, vehicle=None, objective: str = 'itse') -> tuple:
        return LQR_WEIGHT_LOWER, LQR_WEIGHT_UPPER

    def gains(self, positions, spec) -> np.ndarray:
        from qc_controller.lqr import lqr_gains
        from qc_model.conventions import parse_convention

        convention = parse_convention(spec.state_convention)
        return designed_gains(positions, self.dimensions, lambda logs: lqr_gains(
            spec.vehicle, 10.0 ** logs[:4], 10.0 ** logs[4], convention))

    def seed_position(self, design: str, spec, fit: dict = None) -> list:
        return lqr_design_position(DESIGN_Q, DESIGN_R)
