"""The gains themselves, K = [K1, K2, K3, K4] (the paper's search): by default the paper's
Table 2 bounds for ITSE; for ride, bounds that scale with the car (``car_gain_bounds``)."""

import numpy as np

from qc_tuner.baselines.plain_lqr import DESIGN_Q, DESIGN_R
from qc_tuner.samplers.pso import PAPER_LOWER, PAPER_UPPER
from qc_tuner.spaces.base import SearchSpace

__all__ = ['GainsSpace', 'car_gain_bounds']


def car_gain_bounds(vehicle) -> tuple:
    """``(lower, upper)`` gains that scale with ``vehicle``, symmetric about 0: 20 times the
    suspension spring k1 on the first state (travel or body height) [N/m], 2 times the tyre's
    k2 on the third (tyre deflection or wheel height) [N/m], and 50 times the critical damping
    of the body on its spring and of the wheel on its tyre on the rates [N s/m]; they hold
    skyhook dampers far past what the actuator can follow and the comfort LQR designs."""
    k1, k2 = vehicle.suspension_stiffness, vehicle.tire_stiffness
    m1, m2 = vehicle.sprung_mass, vehicle.unsprung_mass
    upper = (20.0 * k1, 100.0 * (k1 * m1) ** 0.5, 2.0 * k2, 100.0 * (k2 * m2) ** 0.5)
    return tuple(-bound for bound in upper), upper


class GainsSpace(SearchSpace):
    name = 'gains'
    dimensions = 4
    seeds = ('lqr', 'passive', 'skyhook', 'comfort_lqr', 'fixed_damping', 'groundhook', 'hybrid',
             'skyhook_passive')

    def default_bounds(self, vehicle=None, objective: str = 'itse') -> tuple:
        if objective == 'itse' or vehicle is None:
            return PAPER_LOWER, PAPER_UPPER
        return car_gain_bounds(vehicle)

    def gains(self, positions, spec) -> np.ndarray:
        return np.asarray(positions, dtype=float).reshape(-1, 4).copy()

    def seed_position(self, design: str, spec, fit: dict = None) -> list:
        if fit is not None:
            return [float(k) for k in fit['gains']]
        if design == 'passive':
            return [0.0] * 4
        from qc_controller.lqr import lqr_gains
        from qc_model.conventions import parse_convention
        return [float(k) for k in lqr_gains(spec.vehicle, [DESIGN_Q] * 4, DESIGN_R,
                                            parse_convention(spec.state_convention))]
