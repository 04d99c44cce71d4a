"""What the swarm searches: the gains themselves (the paper) or LQR weights (ROS-free).

``gains``: a position is K = [K1, K2, K3, K4] (the paper's Table 2 bounds by default).
``lqr_weights``: a position is [log10 q1, ..., log10 q4, log10 r]; K = lqr(A, B, diag(q), r) by
python-control on the episode's car in its state convention, so every particle stabilises the
model and the swarm searches a smooth, bounded space spanning decades.
"""

import numpy as np

from qc_model.choices import not_allowed
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.pso import PAPER_LOWER, PAPER_UPPER

__all__ = ['SEARCH_SPACES', 'default_bounds', 'gains_of', 'lqr_design_position']

SEARCH_SPACES = ('gains', 'lqr_weights')
LQR_WEIGHT_LOWER = (-2.0, -2.0, -2.0, -2.0, -10.0)
LQR_WEIGHT_UPPER = (8.0, 8.0, 8.0, 8.0, -2.0)


def _check(search_space):
    if search_space not in SEARCH_SPACES:
        raise ValueError(not_allowed('search_space', search_space, SEARCH_SPACES))


def default_bounds(search_space: str):
    """``(lower, upper)`` of ``search_space``: the paper's Table 2 for ``gains``."""
    _check(search_space)
    if search_space == 'gains':
        return PAPER_LOWER, PAPER_UPPER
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
    from qc_controller.lqr import lqr_gains
    from qc_model.conventions import parse_convention

    convention = parse_convention(spec.state_convention)
    gains = np.full((len(positions), 4), np.nan)
    for row, weights in enumerate(positions.reshape(-1, 5)):
        try:
            gains[row] = lqr_gains(spec.vehicle, 10.0 ** weights[:4], 10.0 ** weights[4],
                                   convention)
        except ValueError:
            pass
    return gains
