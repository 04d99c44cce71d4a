"""What the swarm searches: the gains themselves (the paper), LQR weights or comfort-LQR
weights (ROS-free).

``gains``: a position is K = [K1, K2, K3, K4] (by default the paper's Table 2 bounds for ITSE;
for ride, bounds that scale with the car: ``car_gain_bounds``).
``lqr_weights``: a position is [log10 q1, ..., log10 q4, log10 r]; K = lqr(A, B, diag(q), r) by
python-control on the episode's car in its state convention, so every particle stabilises the
model and the swarm searches a smooth, bounded space spanning decades.
``comfort_lqr``: a position is [log10 rho1, log10 rho2, log10 r] of Hrovat's comfort LQR
(``qc_controller.lqr.comfort_lqr_gains``, on the deflection state).
"""

import numpy as np

from qc_model.choices import not_allowed
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.samplers.pso import PAPER_LOWER, PAPER_UPPER

__all__ = ['DIMENSIONS', 'SEARCH_SPACES', 'car_gain_bounds', 'default_bounds', 'gains_of',
           'lqr_design_position']

SEARCH_SPACES = ('gains', 'lqr_weights', 'comfort_lqr')
DIMENSIONS = {'gains': 4, 'lqr_weights': 5, 'comfort_lqr': 3}
LQR_WEIGHT_LOWER = (-2.0, -2.0, -2.0, -2.0, -10.0)
LQR_WEIGHT_UPPER = (8.0, 8.0, 8.0, 8.0, -2.0)
COMFORT_LOWER = (-2.0, 0.0, -9.0)
COMFORT_UPPER = (8.0, 10.0, -2.0)


def _check(search_space):
    if search_space not in SEARCH_SPACES:
        raise ValueError(not_allowed('search_space', search_space, SEARCH_SPACES))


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


def default_bounds(search_space: str, vehicle=None, objective: str = 'itse'):
    """``(lower, upper)`` of ``search_space``: for ``gains`` the paper's Table 2 (objective
    ``itse``) or ``car_gain_bounds(vehicle)`` (``ride``)."""
    _check(search_space)
    if search_space == 'gains':
        if objective == 'itse' or vehicle is None:
            return PAPER_LOWER, PAPER_UPPER
        return car_gain_bounds(vehicle)
    if search_space == 'comfort_lqr':
        return COMFORT_LOWER, COMFORT_UPPER
    return LQR_WEIGHT_LOWER, LQR_WEIGHT_UPPER


def lqr_design_position(q: float, r: float) -> list:
    """The ``lqr_weights`` position of the design Q = q I, R = r."""
    return [float(np.log10(q))] * 4 + [float(np.log10(r))]


def gains_of(search_space: str, positions, spec: EpisodeSpec) -> np.ndarray:
    """The gains ``(p, 4)`` that swarm positions ``(p, d)`` stand for; a row the LQR design
    cannot solve is NaN (it then costs +inf)."""
    _check(search_space)
    positions = np.asarray(positions, dtype=float)
    if search_space == 'gains':
        return positions.reshape(-1, 4).copy()
    from qc_controller.lqr import comfort_lqr_gains, lqr_gains
    from qc_model.conventions import parse_convention

    convention = parse_convention(spec.state_convention)
    rows = positions.reshape(-1, DIMENSIONS[search_space])
    gains = np.full((len(rows), 4), np.nan)
    for row, weights in enumerate(rows):
        try:
            if search_space == 'comfort_lqr':
                gains[row] = comfort_lqr_gains(spec.vehicle, *(10.0 ** weights))
            else:
                gains[row] = lqr_gains(spec.vehicle, 10.0 ** weights[:4], 10.0 ** weights[4],
                                       convention)
        except ValueError:
            pass
    return gains
