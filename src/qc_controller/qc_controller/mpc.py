"""Model-predictive control of the quarter car on OSQP: the preview LQ's cost over a horizon of
``H`` steps with the car's limits as constraints (ROS-free).

The model, the cost per step and the road increments ahead are the preview LQ's
(``qc_controller.preview_lq``): heights above the road now, the lag as a state, the look-ahead
as the road over the horizon (level beyond it). The horizon ends on the preview LQ's Riccati
cost-to-go ``x_H' P x_H``, so with no constraint active the first move is the preview LQ's.
One QP per step, in the sparse form (inputs, states and slacks all variables, the dynamics as
equalities), set up and factorised once; each step changes only its right-hand sides and the
linear term, and starts from the last solution moved on by one step (a shifted warm start)::

    min  sum_j  x_j'Q x_j + 2 x_j'N u_j + u_j'R u_j  +  x_H'P x_H  +  rho sum_j (s_j + t_j)
    s.t. x_{j+1} = Phi x_j + G_u u_j + G_d d_j,      |u_j| <= force_limit   (hard)
         |z1 - z2|_j <= travel_limit + s_j,  tyre load_j >= -t_j,  s, t >= 0

A solve that fails or takes longer than ``time_limit`` [s] (0: no limit; the update and the
solve, by the wall clock) falls back to the preview LQ for that step (counted in
``fallbacks``).
"""

from dataclasses import dataclass
import math
import time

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
OSQP_SETTINGS = {'verbose': False, 'warm_starting': True, 'polishing': False, 'rho': 3.0,
                 'eps_abs': 1e-3, 'eps_rel': 1e-3, 'max_iter': 4000}
"""The solver's settings: the last plan, one step on, warm-starts the next. On the scaled
variables (``_ScaledModel``) a step of rho 3 takes 25 iterations on ISO roads and at most
about 125 on a 0.12 m pot-hole, and its force is within 7 N of a solve to 1e-8 (rho 1: 50 and
325, rho 0.1: hundreds; bench/mpc_cost.py)."""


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
        self.time_limit = float(time_limit)
        self.fallbacks = 0
        phi, g_u, g_d = sampled_car(vehicle, dt, lag_time_constant)
        Q, R, N = ride_cost(vehicle, ride_weights, lagged=lag_time_constant > 0)
        model = _ScaledModel(phi, g_u, g_d, Q, R, N, self.fallback.cost_to_go)
        self._model = model
        # the tyre rows in metres of tyre deflection (per k2), as the travel rows are
        k2 = vehicle.tire_stiffness
        self._static_load = (vehicle.sprung_mass + vehicle.unsprung_mass) * STANDARD_GRAVITY / k2
        tyre = (1.0, vehicle.tire_damping / k2)
        limits = MpcLimits(limits.force_limit / model.force_unit, limits.travel_limit,
                           limits.no_lift_off)
        problem = _qp(model, horizon, limits, tyre)
        self._layout, self._l, self._u = problem['layout'], problem['l'], problem['u']
        self._linear, self._shift = problem['linear'], problem['shift']
        self._tyre_rate = tyre[1]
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
        q, low, high = self._step_terms(relative / self._model.state_scale, increments)
        timed = self.time_limit > 0
        started = time.perf_counter() if timed else 0.0
        self._solver.update(q=q, l=low, u=high)
        result = self._solver.solve(raise_error=False)
        # OSQP looks at its time limit only every few iterations: the deadline is kept here
        late = timed and time.perf_counter() - started > self.time_limit
        if late or result.info.status_val not in (1, 2) or not np.isfinite(result.x[0]):
            self.fallbacks += 1  # 1 solved, 2 solved inaccurate; else (max iter, time, ...)
            return self.fallback.force(state, road_now, lookahead, applied)
        # the plan one step on starts the next solve: a receding horizon moves by one step
        variables, rows = self._shift
        self._solver.warm_start(x=result.x[variables], y=result.y[rows])
        force = float(result.x[self._layout['u']][0]) * self._model.force_unit
        limit = self.limits.force_limit
        # the bound is hard: what OSQP's tolerance lets past it is not the plan's
        return min(max(force, -limit), limit) if limit > 0 else force

    def _step_terms(self, scaled, increments):
        """This step's linear cost and bounds: the start state (scaled) and the road over the
        horizon enter the first dynamics row, the cross term of step 0 and the tyre rows."""
        model, layout = self._model, self._layout
        low, high, q = self._l.copy(), self._u.copy(), self._linear.copy()
        q[layout['u'].start] = 2.0 * scaled @ model.N[:, 0]
        rhs = np.outer(increments, model.g_d[:, 0])  # G_d d_j, (H, n)
        rhs[0] += model.phi @ scaled
        rows = layout['dynamics']
        low[rows] = high[rows] = rhs.reshape(-1)
        if 'tyre' in layout:  # (k2 (zr - z2) + b2 (zr' - z2') + static) / k2 >= -t
            low[layout['tyre']] = -self._static_load - self._tyre_rate * increments / self.dt
        return q, low, high


class _ScaledModel:
    """The sampled car and its cost in the QP's variables: each state in units of its typical
    size (``1 / sqrt(Q_ii)``: metres of the order a comfort cost weighs, the force in units of
    ``1 / sqrt(R)``), so OSQP sees variables of one scale and converges in tens of iterations
    rather than hundreds (bench/mpc_cost.py)."""

    def __init__(self, phi, g_u, g_d, Q, R, N, P):
        diagonal = np.diag(Q)
        fallback = 1.0
        self.force_unit = float(np.clip(1.0 / math.sqrt(R[0, 0]), 1.0, 1e4))
        scale = np.where(diagonal > 0, 1.0 / np.sqrt(np.where(diagonal > 0, diagonal, 1.0)),
                         fallback)
        if phi.shape[0] == 5:  # the applied force: in the command's units
            scale[4] = self.force_unit
        self.state_scale = scale
        D, inverse = np.diag(scale), np.diag(1.0 / scale)
        self.phi = inverse @ phi @ D
        self.g_u = inverse @ g_u * self.force_unit
        self.g_d = inverse @ g_d
        self.Q, self.P = D @ Q @ D, D @ P @ D
        self.R = R * self.force_unit ** 2
        self.N = D @ N * self.force_unit

    @property
    def states(self) -> int:
        return self.phi.shape[0]


def _increments(road_now, lookahead, horizon) -> np.ndarray:
    heights = np.concatenate([[road_now], np.asarray(lookahead, dtype=float)])[:horizon + 1]
    increments = np.zeros(horizon)
    increments[:heights.size - 1] = np.diff(heights)
    return increments


def _qp(model: _ScaledModel, horizon: int, limits: MpcLimits, tyre) -> dict:
    """The sparse QP: variables ``[u_0..u_{H-1}, x_1..x_H, s_1..s_H, t_1..t_H]`` (the slacks
    only for the limits there are), its constant matrices, default bounds and the index that
    shifts a plan by one step."""
    n, H = model.states, horizon
    widths = {'u': 1, 'x': n, 's': int(limits.travel_limit > 0), 't': int(limits.no_lift_off)}
    layout, size = {}, 0  # the variables' slices; the rows' follow
    for name, width in widths.items():
        layout[name] = slice(size, size + H * width)
        size += H * width
    blocks = [_dynamics_rows(model, H, size)] + _limit_rows(model, H, size, layout, limits,
                                                            tyre)
    A = sparse.vstack([block[0] for block in blocks], format='csc')
    low = np.concatenate([block[1] for block in blocks])
    high = np.concatenate([block[2] for block in blocks])
    row_widths, rows = [], 0
    for name, (matrix, _, _, width) in zip(_row_names(layout), blocks):
        layout[name] = slice(rows, rows + matrix.shape[0])
        rows += matrix.shape[0]
        row_widths.append(width)
    linear = np.zeros(size)
    linear[layout['s']] = linear[layout['t']] = SLACK_WEIGHT
    variables = _shift_index(H, [widths[name] for name in widths])
    return {'P': _hessian(model, H, size, layout), 'A': A, 'l': low, 'u': high,
            'layout': layout, 'linear': linear,
            'shift': (variables, _shift_index(H, row_widths))}


def _row_names(layout) -> list:
    names = ['dynamics', 'force']
    if layout['s'].stop > layout['s'].start:
        names += ['travel+', 'travel-']
    if layout['t'].stop > layout['t'].start:
        names.append('tyre')
    return names + [f'{slack} >= 0' for slack in ('s', 't')
                    if layout[slack].stop > layout[slack].start]


def _shift_index(horizon: int, widths) -> np.ndarray:
    """For blocks of ``horizon`` items ``widths`` wide each, laid one after the other, where
    each entry of a plan one step on comes from (the last item repeats)."""
    index, start = [], 0
    for width in widths:
        items = np.minimum(np.arange(horizon) + 1, horizon - 1)
        index.append(start + (items[:, None] * width + np.arange(width)).reshape(-1))
        start += horizon * width
    return np.concatenate(index).astype(int) if index else np.zeros(0, int)


def _hessian(model, H, size, layout):
    """The cost's upper triangle, ``2 x`` as OSQP takes ``x'Px / 2``: x_0 is given (its Q term
    is constant, its cross term linear: ``MpcLaw._step_terms``), x_H ends on ``P``."""
    n, x0 = model.states, layout['x'].start
    hessian = sparse.lil_matrix((size, size))
    hessian[layout['u'], layout['u']] = sparse.eye(H) * model.R[0, 0]
    for j in range(1, H):  # x_j (j = 1..H-1) with u_j
        rows = slice(x0 + (j - 1) * n, x0 + j * n)
        hessian[rows, rows] = model.Q
        hessian[rows, j] = model.N
        hessian[j, rows] = model.N.T
    last = slice(x0 + (H - 1) * n, x0 + H * n)
    hessian[last, last] = model.P
    for slack in (layout['s'], layout['t']):
        count = slack.stop - slack.start
        if count:
            hessian[slack, slack] = sparse.eye(count) * SLACK_QUADRATIC
    return sparse.triu(hessian.tocsc() * 2.0, format='csc')


def _dynamics_rows(model, H, size):
    """``x_{j+1} - Phi x_j - G_u u_j = G_d d_j`` (``+ Phi x_0`` for j = 0: set each step)."""
    n, x0 = model.states, H
    rows = sparse.lil_matrix((H * n, size))
    for j in range(H):
        at = slice(j * n, (j + 1) * n)
        rows[at, x0 + j * n:x0 + (j + 1) * n] = sparse.eye(n)
        rows[at, j] = -model.g_u
        if j:
            rows[at, x0 + (j - 1) * n:x0 + j * n] = -model.phi
    return rows, np.zeros(H * n), np.zeros(H * n), n


def _limit_rows(model, H, size, layout, limits, tyre) -> list:
    """``(rows, low, high, width)`` of the force bound, the soft travel limit both ways, the
    soft no lift-off and the slacks' signs; states back in metres through ``state_scale``."""
    scale, x0, n = model.state_scale, layout['x'].start, model.states
    bound = limits.force_limit if limits.force_limit > 0 else np.inf
    out = [(sparse.eye(H, size, format='lil'), np.full(H, -bound), np.full(H, bound), 1)]
    s, t = layout['s'], layout['t']
    if s.stop > s.start:  # +-(z1 - z2) - s <= L
        for sign in (1.0, -1.0):
            rows = sparse.lil_matrix((H, size))
            for j in range(H):
                at = x0 + j * n
                rows[j, at], rows[j, at + 2] = sign * scale[0], -sign * scale[2]
                rows[j, s.start + j] = -1.0
            out.append((rows, np.full(H, -np.inf), np.full(H, limits.travel_limit), 1))
    if t.stop > t.start:  # -(z2 - zr) - b2/k2 (z2' - zr') + t >= -static - b2/k2 zr'
        k2, b2 = tyre
        rows = sparse.lil_matrix((H, size))
        for j in range(H):
            at = x0 + j * n
            rows[j, at + 2], rows[j, at + 3] = -k2 * scale[2], -b2 * scale[3]
            rows[j, t.start + j] = 1.0
        out.append((rows, np.zeros(H), np.full(H, np.inf), 1))
    for slack in (s, t):
        count = slack.stop - slack.start
        if count:
            rows = sparse.hstack([sparse.csr_matrix((count, slack.start)), sparse.eye(count),
                                  sparse.csr_matrix((count, size - slack.stop))])
            out.append((rows, np.zeros(count), np.full(count, np.inf), 1))
    return out
