"""An independent construction of the quarter car and its exact step, for checking the product.

Written from eqs. 4-5 as mass, damping and stiffness matrices (not from qc_plant's A), and
discretised in closed form with A^-1 (not with the augmented matrix exponential qc_plant uses).
"""

import numpy as np
from scipy.linalg import expm

TABLE1 = dict(m1=300.0, m2=59.0, k1=17_000.0, k2=180_000.0, b1=500.0, b2=1_050.0)
GRAVITY = 9.80665  # [m/s^2], standard gravity: the static tyre load is (m1 + m2) GRAVITY


def second_order(m1, m2, k1, k2, b1, b2):
    """M q'' + C q' + K q = F_u u + F_r zr + F_rd zr', q = [z1, z2]."""
    M = np.diag([m1, m2])
    C = np.array([[b1, -b1], [-b1, b1 + b2]])
    K = np.array([[k1, -k1], [-k1, k1 + k2]])
    F_u = np.array([1.0, -1.0])
    F_r = np.array([0.0, k2])
    F_rd = np.array([0.0, b2])
    return M, C, K, F_u, F_r, F_rd


def state_space(actuator_on_unsprung=True, **params):
    """A, B, E (road height and rate columns) in x = [z1, z1', z2, z2']."""
    M, C, K, F_u, F_r, F_rd = second_order(**params)
    if not actuator_on_unsprung:
        F_u = np.array([1.0, 0.0])
    Minv = np.linalg.inv(M)
    # first-order form in [q, q'] then reorder to [z1, z1', z2, z2']
    A_qq = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
    B_q = np.concatenate([np.zeros(2), Minv @ F_u])
    E_q = np.column_stack([np.concatenate([np.zeros(2), Minv @ F_r]),
                           np.concatenate([np.zeros(2), Minv @ F_rd])])
    order = [0, 2, 1, 3]
    A = A_qq[np.ix_(order, order)]
    return A, B_q[order].reshape(4, 1), E_q[order, :]


class ExactStep:
    """x_{k+1} for u held and zr linear over [0, h], by closed-form integrals (A invertible)."""

    def __init__(self, A, B, E, h):
        A_inv = np.linalg.inv(A)
        self.phi = expm(A * h)
        psi0 = A_inv @ (self.phi - np.eye(4))      # int_0^h e^{A s} ds
        psi1 = A_inv @ (psi0 - h * np.eye(4))      # int_0^h e^{A (h - t)} t dt
        self.h = h
        self.B, self.E0, self.E1 = B[:, 0], E[:, 0], E[:, 1]
        self.psi0, self.psi1 = psi0, psi1

    def __call__(self, x, u, zr0, zr1):
        slope = (zr1 - zr0) / self.h
        return (self.phi @ x + self.psi0 @ (self.B * u + self.E0 * zr0 + self.E1 * slope)
                + self.psi1 @ (self.E0 * slope))


def closed_loop_trajectory(road_heights, gains, convention, dt, **params):
    """States ``(n, 4)`` and forces ``(n,)`` of u = -K x(convention) over the road samples."""
    A, B, E = state_space(**(params or TABLE1))
    step = ExactStep(A, B, E, dt)
    K = np.asarray(gains, dtype=float)
    x = np.zeros(4)
    states, forces = [], []
    for k, zr in enumerate(road_heights):
        if convention == 'absolute':
            feedback = x
        else:
            feedback = np.array([x[0] - x[2], x[1], x[2] - zr, x[3]])
        u = -float(K @ feedback)
        states.append(x)
        forces.append(u)
        if k + 1 < len(road_heights):
            x = step(x, u, zr, road_heights[k + 1])
    return np.array(states), np.array(forces)
