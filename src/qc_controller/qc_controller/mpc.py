"""Model-predictive control of the quarter car on OSQP: the preview LQ's cost over a horizon of
``H`` steps with the car's limits as constraints (ROS-free).

The model, the cost per step and the road increments ahead are the preview LQ's
(``qc_controller.preview_lq``): heights above the road now, the lag as a state, the look-ahead
as the road over the horizon (level beyond it). The horizon ends on the preview LQ's Riccati
cost-to-go ``x_H' P x_H``, so with no constraint active the first move is the preview LQ's.
One QP per step, in the sparse form (inputs, states and slacks all variables, the dynamics as
equalities), set up and factorised once; each step changes only its right-hand sides and the
linear term, and starts from the last solution (warm start)::

    min  sum_j  x_j'Q x_j + 2 x_j'N u_j + u_j'R u_j  +  x_H'P x_H  +  rho sum_j (s_j + t_j)
    s.t. x_{j+1} = Phi x_j + G_u u_j + G_d d_j,      |u_j| <= force_limit   (hard)
         |z1 - z2|_j <= travel_limit + s_j,  tyre load_j >= -t_j,  s, t >= 0

A solve that fails or takes longer than ``time_limit`` falls back to the preview LQ for that
step (counted in ``fallbacks``).
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy import sparse

from qc_controller.preview_lq import LEVEL, design_preview_lq, ride_cost, sampled_car
from qc_model.vehicle import STANDARD_GRAVITY, VehicleParameters

__all__ = ['MpcLimits', 'MpcLaw']

SLACK_WEIGHT, SLACK_QUADRATIC = 1.0e3, 1.0e6
"""The cost of a slack s [m] per step, ``SLACK_WEIGHT s + SLACK_QUADRATIC s^2``: travel beyond
the limit, or tyre pull per k2 (a millimetre costs about as much as 1 m/s^2 of body
acceleration for a step). Found on a 0.12 m pot-hole on the realistic car: a weight of 1e4 or
a purely linear penalty make OSQP take thousands of iterations there; 1e5 lets the travel
through (bench/mpc_cost.py)."""
OSQP_SETTINGS = {'verbose': False, 'warm_starting': True, 'polishing': False, 'rho': 1.0,
                 'eps_abs': 1e-3, 'eps_rel': 1e-3, 'max_iter': 4000}
"""The solver's settings: the last plan warm-starts the next; a force to 1e-3 is far below
what an actuator resolves."""


@dataclass(frozen=True)
class MpcLimits:
    """What the MPC plans within: ``force_limit`` [N] (0: none), ``travel_limit`` [m] on
    ``|z1 - z2|`` (0: none), and, with ``no_lift_off``, a tyre that never pulls."""

    force_limit: float = 0.0
    travel_limit: float = 0.0
    no_lift_off: bool = True


class MpcLaw:
    """The MPC of ``vehicle`` at sample time ``dt`` [s] on ``ride_weights`` over ``horizon``
    steps, seeing ``lookahead_steps`` of road, with an actuator lag of ``lag_time_constant``
    [s]; ValueError naming a bad value."""

    def __init__(self, vehicle: VehicleParameters, dt: float, ride_weights, horizon: int,
                 lookahead_steps: int = 0, lag_time_constant: float = 0.0,
                 limits: MpcLimits = MpcLimits(), time_limit: float = 0.0):
        import osqp

        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise ValueError(f'mpc_horizon = {horizon!r} must be a whole number of steps >= 1')
        self.fallback = design_preview_lq(vehicle, dt, ride_weights, lookahead_steps,
                                          lag_time_constant)
        self.horizon, self.limits, self.dt = horizon, limits, float(dt)
        self.lookahead_steps, self.lag_time_constant = lookahead_steps, lag_time_constant
        self.fallbacks = 0
        phi, g_u, g_d = sampled_car(vehicle, dt, lag_time_constant)
        Q, R, N = ride_cost(vehicle, ride_weights, lagged=lag_time_constant > 0)
        P = _cost_to_go(phi, g_u, Q, R, N)
        # the force in units that make its weight 1: the QP's variables of one scale
        self._unit = float(np.clip(1.0 / math.sqrt(R[0, 0]), 1.0, 1e4))
        g_u, N, R = g_u * self._unit, N * self._unit, R * self._unit ** 2
        limits = MpcLimits(limits.force_limit / self._unit, limits.travel_limit,
                           limits.no_lift_off)
        self._phi, self._g_d, self._N = phi, g_d[:, 0], N[:, 0]
        # the tyre rows in metres of tyre deflection (per k2), as the travel rows are
        k2 = vehicle.tire_stiffness
        self._static_load = (vehicle.sprung_mass + vehicle.unsprung_mass) * STANDARD_GRAVITY / k2
        self._tyre = (1.0, vehicle.tire_damping / k2)
        problem = _qp(phi, g_u, Q, R, N, P, horizon, limits, self._tyre)
        self._layout, self._l, self._u = problem['layout'], problem['l'], problem['u']
        self._linear = problem['linear']
        self._solver = osqp.OSQP()
        settings = dict(OSQP_SETTINGS)
        if time_limit > 0:
            settings['time_limit'] = float(time_limit)
        self._solver.setup(problem['P'], self._linear, problem['A'],
                           self._l, self._u, **settings)

    def force(self, state, road_now: float, lookahead=(), applied: float = 0.0) -> float:
        """The first move [N] of the plan from the absolute state ``[z1, z1', z2, z2']``, the
        road under the wheel now and the heights ahead, as ``PreviewLQ.force`` takes them."""
        relative = np.asarray(state, dtype=float)[:4] - road_now * LEVEL
        if self.lag_time_constant > 0:
            relative = np.append(relative, applied)
        increments = _increments(road_now, lookahead, self.horizon)
        q, low, high = self._step_terms(relative, increments)
        self._solver.update(q=q, l=low, u=high)
        result = self._solver.solve(raise_error=False)
        if result.info.status_val not in (1, 2) or not np.isfinite(result.x[0]):
            self.fallbacks += 1  # 1 solved, 2 solved inaccurate; else (max iter, time, ...)
            return self.fallback.force(state, road_now, lookahead, applied)
        return float(result.x[self._layout['u']][0]) * self._unit

    def _step_terms(self, relative, increments):
        """This step's linear cost and bounds: the start state and the road over the horizon
        enter the first dynamics row, the cross term of step 0 and the tyre rows."""
        layout, low, high = self._layout, self._l.copy(), self._u.copy()
        q = self._linear.copy()
        q[layout['u'].start] = 2.0 * relative @ self._N
        rhs = np.outer(increments, self._g_d)  # G_d d_j, (H, n)
        rhs[0] += self._phi @ relative
        rows = layout['dynamics']
        low[rows] = high[rows] = rhs.reshape(-1)
        if 'tyre' in layout:  # (k2 (zr - z2) + b2 (zr' - z2') + static) / k2 >= -t
            rates = increments / self.dt
            low[layout['tyre']] = -self._static_load - self._tyre[1] * rates
        return q, low, high


def _increments(road_now, lookahead, horizon) -> np.ndarray:
    heights = np.concatenate([[road_now], np.asarray(lookahead, dtype=float)])[:horizon + 1]
    increments = np.zeros(horizon)
    increments[:heights.size - 1] = np.diff(heights)
    return increments


def _cost_to_go(phi, g_u, Q, R, N) -> np.ndarray:
    from scipy.linalg import solve_discrete_are

    return solve_discrete_are(phi, g_u, Q, R, s=N)


def _qp(phi, g_u, Q, R, N, P, horizon, limits, tyre) -> dict:
    """The sparse QP: variables ``[u_0..u_{H-1}, x_1..x_H, s_1..s_H, t_1..t_H]`` (the slacks
    only for the limits there are), its constant matrices and default bounds."""
    n, H = phi.shape[0], horizon
    travel, lift_off = limits.travel_limit > 0, limits.no_lift_off
    u = slice(0, H)
    x = slice(H, H + H * n)
    size = x.stop
    s = slice(size, size + H * travel)
    size = s.stop
    t = slice(size, size + H * lift_off)
    size = t.stop
    # cost: x_0 is given (its Q term is constant, its cross term linear: _step_terms)
    hessian = sparse.lil_matrix((size, size))
    hessian[u, u] = sparse.eye(H) * R[0, 0]
    for j in range(1, H):  # x_j (j = 1..H-1) with u_j
        rows = slice(H + (j - 1) * n, H + j * n)
        hessian[rows, rows] = Q
        hessian[rows, j] = N
        hessian[j, rows] = N.T
    last = slice(H + (H - 1) * n, H + H * n)
    hessian[last, last] = P
    for slack in (s, t):
        if slack.stop > slack.start:
            hessian[slack, slack] = sparse.eye(slack.stop - slack.start) * SLACK_QUADRATIC
    # dynamics: x_{j+1} - Phi x_j - G_u u_j = G_d d_j (+ Phi x_0 for j = 0)
    blocks, low, high = [], [], []
    dynamics = sparse.lil_matrix((H * n, size))
    for j in range(H):
        at = slice(H + j * n, H + (j + 1) * n)
        dynamics[j * n:(j + 1) * n, at] = sparse.eye(n)
        dynamics[j * n:(j + 1) * n, j] = -g_u
        if j:
            dynamics[j * n:(j + 1) * n, H + (j - 1) * n:H + j * n] = -phi
    blocks.append(dynamics)
    low.append(np.zeros(H * n))
    high.append(np.zeros(H * n))
    layout = {'u': u, 'size': size, 'dynamics': slice(0, H * n)}
    rows = H * n
    bound = limits.force_limit if limits.force_limit > 0 else np.inf
    blocks.append(sparse.eye(H, size, format='lil'))
    low.append(np.full(H, -bound))
    high.append(np.full(H, bound))
    rows += H
    if travel:  # z1 - z2 - s <= L and -(z1 - z2) - s <= L
        for sign in (1.0, -1.0):
            rows_travel = sparse.lil_matrix((H, size))
            for j in range(H):
                at = H + j * n
                rows_travel[j, at], rows_travel[j, at + 2] = sign, -sign
                rows_travel[j, s.start + j] = -1.0
            blocks.append(rows_travel)
            low.append(np.full(H, -np.inf))
            high.append(np.full(H, limits.travel_limit))
            rows += H
    if lift_off:
        k2, b2 = tyre
        tyre_rows = sparse.lil_matrix((H, size))
        for j in range(H):
            at = H + j * n
            tyre_rows[j, at + 2], tyre_rows[j, at + 3] = -k2, -b2
            tyre_rows[j, t.start + j] = 1.0
        blocks.append(tyre_rows)
        layout['tyre'] = slice(rows, rows + H)
        low.append(np.zeros(H))  # set each step
        high.append(np.full(H, np.inf))
        rows += H
    for slack in (s, t):
        if slack.stop > slack.start:
            count = slack.stop - slack.start
            blocks.append(sparse.hstack([sparse.csr_matrix((count, slack.start)),
                                         sparse.eye(count),
                                         sparse.csr_matrix((count, size - slack.stop))]))
            low.append(np.zeros(count))
            high.append(np.full(count, np.inf))
            rows += count
    linear = np.zeros(size)
    for slack in (s, t):
        linear[slack] = SLACK_WEIGHT
    return {'P': sparse.triu(hessian.tocsc() * 2.0, format='csc'),
            'A': sparse.vstack(blocks, format='csc'),
            'l': np.concatenate(low), 'u': np.concatenate(high), 'layout': layout,
            'linear': linear}

