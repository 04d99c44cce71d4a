"""Discrete LQ with preview of the road (Tomizuka's preview control on Hrovat's comfort cost).

The car is sampled exactly at the plant's ``dt`` as the plant integrates it (force held, road
linear between samples, ``qc_model.discretize``), with the actuator's first-order lag as a
fifth state when the car has one (``tau f' = u - f``: ``f`` the applied force, fed back from
``actuator_applied``). Heights are taken from the road under the wheel now (``x - zr_k e``,
``e = [1, 0, 1, 0]``): a level road then leaves the car where it is, and the road enters only
through its increments ``d_j = zr_{k+j+1} - zr_{k+j}``::

    x_{k+1} = Phi x_k + G_u u_k + G_d d_0

The look-ahead ``zr_{k+1} .. zr_{k+N}`` gives ``d_0 .. d_{N-1}``, a shift register of
exogenous states (the road level beyond it). Cost per step, on the sampled values::

    z1''^2 + w_travel (z1 - z2)^2 + w_tyre (z2 - zr)^2 + w_force u^2

The feedback ``K`` solves the DARE of ``(Phi, G_u)`` alone (the road does not change the car's
Riccati solution); the preview gains follow from the closed loop ``A_c = Phi - G_u K``::

    u_k = -K x_k - sum_j K_j d_j,   K_j = (R + G_u' P G_u)^-1 G_u' (A_c')^j P G_d

(ROS-free; ``tests/test_preview_lq.py`` checks ``K`` against python-control's ``dlqr`` and the
preview gains against the DARE of the whole augmented system.)
"""

from dataclasses import dataclass
import math
import numbers

import numpy as np
from scipy.linalg import solve_discrete_are

from qc_model.discretize import exact_step_matrices
from qc_model.model import quarter_car
from qc_model.vehicle import VehicleParameters

__all__ = ['PreviewLQ', 'check_ride_weights', 'design_preview_lq', 'ride_cost', 'sampled_car']

LEVEL = np.array([1.0, 0.0, 1.0, 0.0])
"""The car's state that a unit rise of a level road settles it at (both masses up by it)."""


def check_ride_weights(ride_weights) -> tuple:
    """``(w_travel, w_tyre, w_force)`` as floats; ValueError naming what is wrong."""
    try:  # a list, a tuple, an array (rclpy gives array('d'))
        values = tuple(ride_weights)
    except TypeError:
        values = (ride_weights,)
    if len(values) != 3 or any(isinstance(v, bool) or not isinstance(v, numbers.Real)
                               or not math.isfinite(v) or v < 0 for v in values):
        shown = [float(v) if isinstance(v, numbers.Real) else v for v in values]
        raise ValueError(f'ride_weights = {shown!r} must be 3 finite numbers >= 0: '
                         '[w_travel 1/s^4, w_tyre 1/s^4, w_force (m/s^2)^2/N^2]')
    return tuple(float(v) for v in values)


def sampled_car(vehicle: VehicleParameters, dt: float, lag_time_constant: float = 0.0):
    """``(Phi, G_u, G_d)`` of the car sampled at ``dt`` [s] in heights above the road now: ``n``
    states (4, or 5 with the applied force of a lag of ``lag_time_constant`` [s])."""
    model = quarter_car(vehicle)
    A, B, E = model.A, model.B, model.E
    if lag_time_constant > 0:
        tau = lag_time_constant
        A = np.block([[A, B], [np.zeros((1, 4)), -np.ones((1, 1)) / tau]])
        B = np.vstack([np.zeros((4, 1)), [[1.0 / tau]]])
        E = np.vstack([E, np.zeros((1, 2))])
    phi, gamma = exact_step_matrices(A, B, E, dt)
    level = np.zeros(A.shape[0])
    level[:4] = LEVEL
    # phi e + gamma_r0 + gamma_r1 = e (a level road is an equilibrium): only d enters
    return phi, gamma[:, :1], (gamma[:, 2] - level).reshape(-1, 1)


def ride_cost(vehicle: VehicleParameters, ride_weights, lagged: bool = False):
    """``(Q, R, N)`` of the cost per step ``x' Q x + 2 x' N u + u' R u`` on the sampled state
    (heights above the road now; with ``lagged``, the applied force as a fifth state)."""
    w_travel, w_tyre, w_force = check_ride_weights(ride_weights)
    model = quarter_car(vehicle)
    acceleration = model.A[1].copy()  # z1'' = A[1] x + B[1] f, f the force on the body
    force_gain = model.B[1, 0]
    if lagged:  # the applied force is a state; the command moves the body only through it
        row, command = np.append(acceleration, force_gain), 0.0
    else:
        row, command = acceleration, force_gain
    n = row.size
    travel, tyre = np.zeros(n), np.zeros(n)
    travel[0], travel[2], tyre[2] = 1.0, -1.0, 1.0
    Q = np.outer(row, row) + w_travel * np.outer(travel, travel) + w_tyre * np.outer(tyre, tyre)
    R = np.array([[command ** 2 + w_force]])
    N = (row * command).reshape(n, 1)
    return Q, R, N


@dataclass(frozen=True)
class PreviewLQ:
    """A preview LQ design: ``u = -K x_rel - sum_j K_j d_j`` [N]."""

    dt: float                   # its sample time [s]
    feedback: np.ndarray        # K (n,): on [z1, z1', z2, z2'] above the road (, f)
    preview: np.ndarray         # K_j (N,): on the road's next N increments [N/m]
    lag_time_constant: float    # the lag it was designed for [s]; 0 = none
    cost_to_go: np.ndarray      # P (n, n): the DARE's solution, x' P x from here on

    def __post_init__(self):
        # sum_j K_j (h_{j+1} - h_j) as one product with the heights h_0 .. h_N
        gains = self.preview
        weights = np.zeros(gains.size + 1)
        weights[:-1] -= gains
        weights[1:] += gains
        object.__setattr__(self, '_height_weights', weights)

    @property
    def lookahead_steps(self) -> int:
        return int(self.preview.size)

    def force(self, state, road_now: float, lookahead=(), applied: float = 0.0) -> float:
        """The command [N] from the absolute state ``[z1, z1', z2, z2']``, the road under the
        wheel now and the next ``lookahead_steps`` road heights [m] (missing ones: the road
        level beyond the last known), and with a lag the applied force [N]."""
        z1, z1_rate, z2, z2_rate = state[:4]
        feedback = self.feedback
        u = -(feedback[0] * (z1 - road_now) + feedback[1] * z1_rate
              + feedback[2] * (z2 - road_now) + feedback[3] * z2_rate)
        if self.lag_time_constant > 0:
            u -= feedback[4] * applied
        steps = self.preview.size
        if not steps:
            return float(u)
        if len(lookahead) >= steps:  # the plant's look-ahead: one product
            return float(u - self._height_weights[0] * road_now
                         - self._height_weights[1:] @ np.asarray(lookahead[:steps], float))
        heights = np.concatenate([[road_now], np.asarray(lookahead, dtype=float)])
        increments = np.zeros(steps)  # fewer: the road level beyond the last
        increments[:heights.size - 1] = np.diff(heights)
        return float(u - self.preview @ increments)


def design_preview_lq(vehicle: VehicleParameters, dt: float, ride_weights,
                      lookahead_steps: int = 0, lag_time_constant: float = 0.0) -> PreviewLQ:
    """The preview LQ of ``vehicle`` at sample time ``dt`` [s] on ``ride_weights`` with
    ``lookahead_steps`` road samples ahead; ValueError naming a bad value or a cost with no
    stabilising solution."""
    if isinstance(lookahead_steps, bool) or not isinstance(lookahead_steps, numbers.Integral) \
            or lookahead_steps < 0:
        raise ValueError(f'lookahead_steps = {lookahead_steps!r} must be an integer >= 0')
    if not (math.isfinite(lag_time_constant) and lag_time_constant >= 0):
        raise ValueError(f'lag_time_constant = {lag_time_constant!r} must be a finite number '
                         'of seconds >= 0')
    phi, g_u, g_d = sampled_car(vehicle, dt, lag_time_constant)
    Q, R, N = ride_cost(vehicle, ride_weights, lagged=lag_time_constant > 0)
    try:
        P = solve_discrete_are(phi, g_u, Q, R, s=N)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f'no stabilising preview LQ for ride_weights = '
                         f'{list(check_ride_weights(ride_weights))}: {exc}') from None
    scale = R + g_u.T @ P @ g_u
    K = np.linalg.solve(scale, g_u.T @ P @ phi + N.T)
    closed_transposed = (phi - g_u @ K).T
    preview, column = np.empty(lookahead_steps), P @ g_d
    for j in range(lookahead_steps):  # K_j = scale^-1 G_u' (A_c')^j P G_d
        preview[j] = np.linalg.solve(scale, g_u.T @ column).item()
        column = closed_transposed @ column
    return PreviewLQ(float(dt), K.reshape(-1), preview, float(lag_time_constant), P)
