"""The quarter car sampled with the force held, and its discrete LQR, computed here: A and B
from ``reference_model`` (mass, damping and stiffness matrices), the sampling by one matrix
exponential of ``[[A, B], [0, 0]] dt``, the gains from scipy's DARE (not qc_model's or
python-control's code)."""

import numpy as np
from scipy.linalg import expm, solve_discrete_are

from qc_model.conventions import StateConvention
from support.reference_model import TABLE1, state_space

# x_d = T x (the road aside): travel, body rate, tyre deflection, wheel rate
DEFLECTION = np.array([[1.0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def reference_model(convention):
    """A, B of table 1's car in the state ``convention`` names."""
    A, B, _ = state_space(**TABLE1)
    if convention is StateConvention.ABSOLUTE:
        return A, B
    return DEFLECTION @ A @ np.linalg.inv(DEFLECTION), DEFLECTION @ B


def reference_zoh(convention, dt):
    """Phi, Gamma of x' = A x + B u with u held over dt [s]."""
    A, B = reference_model(convention)
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4:] = A, B
    F = expm(M * dt)
    return F[:4, :4], F[:4, 4:]


def reference_radius(convention, dt, gains):
    """Spectral radius of Phi - Gamma K."""
    phi, gamma = reference_zoh(convention, dt)
    return np.abs(np.linalg.eigvals(phi - gamma @ np.reshape(gains, (1, 4)))).max()


def reference_dlqr(convention, dt, q_diag, r):
    """K = (R + G' P G)^-1 G' P Phi, P the DARE's stabilising solution."""
    phi, gamma = reference_zoh(convention, dt)
    Q, R = np.diag(q_diag), np.array([[r]])
    P = solve_discrete_are(phi, gamma, Q, R)
    return np.linalg.solve(R + gamma.T @ P @ gamma, gamma.T @ P @ phi).reshape(4)
