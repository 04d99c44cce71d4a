"""The preview LQ's ``ride_weights`` (``law: preview_lq``): a position is [log10 w_travel,
log10 w_tyre, log10 w_force]; a candidate sets the law and the weights on qc_controller, which
designs for the car and look-ahead the plant announces (``qc_controller.preview_lq``)."""

import numpy as np

from qc_tuner.baselines.preview_lq import PreviewDesign
from qc_tuner.spaces.base import Candidate, SearchSpace

__all__ = ['RIDE_WEIGHTS_LOWER', 'RIDE_WEIGHTS_UPPER', 'RideWeightsSpace']

RIDE_WEIGHTS_LOWER = (1.0, 2.0, -9.0)
RIDE_WEIGHTS_UPPER = (6.0, 7.0, -4.0)
"""log10 of [w_travel 1/s^4, w_tyre 1/s^4, w_force (m/s^2)^2/N^2]: the comfort LQR's fitted
range (``qc_tuner.baselines.comfort_lqr.COMFORT_LQR_GRID``), w_force down to a hundredth of
its floor (the discrete design with a lag keeps its force through the lag's state)."""


class RideWeightsSpace(SearchSpace):
    name = 'ride_weights'
    dimensions = 3
    record_key = 'values'
    seeds = ('preview_lq', 'discrete_comfort_lqr')

    def default_bounds(self, vehicle=None, objective: str = 'itse') -> tuple:
        return RIDE_WEIGHTS_LOWER, RIDE_WEIGHTS_UPPER

    def design(self, position) -> PreviewDesign:
        return PreviewDesign(tuple(float(10.0 ** value) for value in position))

    def candidates(self, positions, spec) -> list:
        out = []
        for position in positions:
            design = self.design(position)
            out.append(Candidate((), {'controller': design.parameters()}, design.ride_weights))
        return out

    def seed_position(self, design: str, spec, fit: dict = None) -> list:
        """The fitted law's weights, in the box."""
        logs = np.log10(list(fit['parameters'].values()))
        return [float(v) for v in np.clip(logs, RIDE_WEIGHTS_LOWER, RIDE_WEIGHTS_UPPER)]

    def best_gains(self, position, spec):
        return None  # a law, not gains (``best_parameters``)

    def best_parameters(self, position) -> dict:
        return {'/controller:ride_weights': list(self.design(position).ride_weights)}

    def describe(self, position, spec) -> str:
        weights = self.design(position).ride_weights
        return f'ride_weights = [{", ".join(f"{w:.4g}" for w in weights)}]'
