"""LQR design of the full-state feedback gains with python-control."""

import math

import control
import numpy as np

from qc_model.conventions import StateConvention, design_model
from qc_model.model import quarter_car
from qc_model.vehicle import VehicleParameters

__all__ = ['check_weights', 'lqr_gains']


def check_weights(q_diag, r) -> str:
    """'' if ``diag(q_diag)`` and ``r`` are valid LQR weights, else the reason they are not."""
    q = list(q_diag)
    if len(q) != 4:
        return f'lqr_q_diag = {q} has {len(q)} elements; it needs exactly 4'
    if not all(math.isfinite(v) and v >= 0.0 for v in q) or not any(v > 0.0 for v in q):
        return (f'lqr_q_diag = {q} must be 4 finite numbers >= 0, not all 0 '
                '(Q positive semi-definite)')
    if not (math.isfinite(r) and r > 0.0):
        return f'lqr_r = {r!r} must be a finite number > 0 (R positive definite)'
    return ''


def lqr_gains(vehicle: VehicleParameters, q_diag, r: float,
              convention: StateConvention = StateConvention.ABSOLUTE) -> np.ndarray:
    """Gains ``K`` ``(4,)`` minimising ``J = int x' Q x + r u^2 dt`` for ``u = -K x``.

    Parameters
    ----------
    vehicle : VehicleParameters
        The car the gains are designed for.
    q_diag : 1D array_like, shape (4,)
        Diagonal of Q, in the units of ``convention``'s state.
    r : float
        Weight on the actuator force [1/N^2].
    convention : StateConvention
        Which state the gains multiply.

    Raises
    ------
    ValueError
        If the weights are invalid or the Riccati equation has no stabilising solution.

    Examples
    --------
    >>> from qc_model.vehicle import vehicle_preset
    >>> lqr_gains(vehicle_preset('table1'), [1000] * 4, 1e-4).round(1)
    array([   291.6,   2918.8, -21633. ,  -1884.8])
    """
    reason = check_weights(q_diag, r)
    if reason:
        raise ValueError(reason)
    model = design_model(quarter_car(vehicle), convention)
    try:
        K, _, _ = control.lqr(model.A, model.B, np.diag(np.asarray(q_diag, dtype=float)),
                              np.array([[float(r)]]))
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise ValueError(f'no stabilising LQR for lqr_q_diag = {list(q_diag)}, lqr_r = {r}: '
                         f'{exc}') from None
    return np.asarray(K, dtype=float).reshape(4)
