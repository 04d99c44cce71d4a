"""The plain LQR, Q = DESIGN_Q I, R = DESIGN_R, by python-control on the car in one state
convention (the paper's absolute state, or the deflection state)."""

from qc_tuner.baselines.base import Baseline

__all__ = ['DESIGN_Q', 'DESIGN_R', 'PlainLqr']

DESIGN_Q, DESIGN_R = 1000.0, 1e-4
"""The plain LQR design Q = DESIGN_Q I, R = DESIGN_R: a baseline, and the tuner's ``lqr``
seed design."""


class PlainLqr(Baseline):
    space = 'lqr_weights'
    parameters = {'q_diag': DESIGN_Q, 'r': DESIGN_R}

    def __init__(self, state_convention: str):
        self.state_convention = state_convention
        self.name = f'lqr_{state_convention}'

    def design(self, vehicle) -> list:
        from qc_controller.lqr import lqr_gains
        from qc_model.conventions import parse_convention
        return [float(k) for k in lqr_gains(vehicle, [DESIGN_Q] * 4, DESIGN_R,
                                            parse_convention(self.state_convention))]
