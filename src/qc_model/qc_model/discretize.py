"""Exact discretisation of the quarter car over one sample (contract section 3).

Over ``[t_k, t_k + dt]`` the force ``u`` is held (zero-order hold) and the road height varies
linearly from ``zr_k`` to ``zr_{k+1}``, so ``zr' = (zr_{k+1} - zr_k) / dt`` over the step. With
those inputs the step is exact::

    x_{k+1} = Phi x_k + gamma_u u_k + gamma_r0 zr_k + gamma_r1 zr_{k+1}

computed from one matrix exponential of the model augmented with the input's dynamics
(``u' = 0``, ``zr' = s``, ``s' = 0``).
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy.linalg import expm

from qc_model.model import StateSpace

__all__ = ['Discretization', 'discretize', 'exact_step_matrices']


@dataclass(frozen=True)
class Discretization:
    """One exact step of length ``dt`` [s]; ``phi`` ``(4, 4)``, ``gamma`` ``(4, 3)`` whose
    columns multiply ``[u_k, zr_k, zr_{k+1}]``."""

    dt: float
    phi: np.ndarray
    gamma: np.ndarray

    def step(self, x, force, road_now, road_next):
        """``x_{k+1}`` ``(4,)`` from ``x_k`` ``(4,)``, force [N] and road heights [m]."""
        return self.phi @ x + self.gamma @ np.array([force, road_now, road_next])


def discretize(model: StateSpace, dt: float) -> Discretization:
    """Exact step of ``model`` for sample time ``dt`` [s], u held, road linear.

    Examples
    --------
    >>> from qc_model.model import quarter_car
    >>> from qc_model.vehicle import vehicle_preset
    >>> d = discretize(quarter_car(vehicle_preset('table1')), 0.001)
    >>> d.gamma.shape
    (4, 3)
    """
    phi, gamma = exact_step_matrices(model.A, model.B, model.E, dt)
    return Discretization(float(dt), phi, gamma)


def exact_step_matrices(A, B, E, dt: float):
    """``(phi, gamma)`` of ``x' = A x + B u + E [zr, zr']`` of any order n over one sample
    ``dt`` [s], u held and the road linear: ``x_{k+1} = phi x_k + gamma [u_k, zr_k,
    zr_{k+1}]`` (``gamma`` ``(n, 3)``). ``discretize`` is this for the quarter car; a design
    with the actuator's lag as a fifth state calls it on its own matrices."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f'dt = {dt!r} must be a finite number of seconds > 0')
    A, B, E = (np.asarray(m, dtype=float) for m in (A, B, E))
    n = A.shape[0]
    # Augmented state [x, u, zr, s]: u' = 0, zr' = s, s' = 0, and x' = A x + B u + E [zr, s].
    M = np.zeros((n + 3, n + 3))
    M[:n, :n] = A
    M[:n, n] = B.reshape(n)
    M[:n, n + 1:n + 3] = E
    M[n + 1, n + 2] = 1.0
    F = expm(M * dt)
    phi = F[:n, :n]
    gamma_u, gamma_zr, gamma_s = F[:n, n], F[:n, n + 1], F[:n, n + 2]
    # s = (zr_{k+1} - zr_k) / dt
    return phi, np.column_stack([gamma_u, gamma_zr - gamma_s / dt, gamma_s / dt])
