"""The preview LQ design (qc_controller.preview_lq) against independent computations: the
feedback against python-control's dlqr on the car sampled by python-control's c2d, the
preview gains against the DARE of the whole system with the road's shift register, the
sampled car against the plant's own exact step, and what the preview is worth on a bump."""

import control
import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from qc_controller.preview_lq import design_preview_lq, ride_cost, sampled_car
from qc_model.discretize import discretize
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset

DT = 0.002
WEIGHTS = (2.0e4, 1.0e5, 1.0e-6)


def car():
    return vehicle_preset('table1')


def by_hand(vehicle, lag=0.0):
    """The continuous car (with the lag as a fifth state) and the per-step cost, written out
    from the vehicle's parameters."""
    m1, m2 = vehicle.sprung_mass, vehicle.unsprung_mass
    k1, k2 = vehicle.suspension_stiffness, vehicle.tire_stiffness
    b1, b2 = vehicle.suspension_damping, vehicle.tire_damping
    A = np.array([[0, 1, 0, 0], [-k1 / m1, -b1 / m1, k1 / m1, b1 / m1], [0, 0, 0, 1],
                  [k1 / m2, b1 / m2, -(k1 + k2) / m2, -(b1 + b2) / m2]])
    B = np.array([[0], [1 / m1], [0], [-1 / m2]])
    accel = np.array([-k1 / m1, -b1 / m1, k1 / m1, b1 / m1])
    w_travel, w_tyre, w_force = WEIGHTS
    if lag:
        A = np.block([[A, B], [np.zeros((1, 4)), np.array([[-1 / lag]])]])
        B = np.array([[0], [0], [0], [0], [1 / lag]])
        row, b = np.append(accel, 1 / m1), 0.0
    else:
        row, b = accel, 1 / m1
    n = row.size
    Q = np.outer(row, row)
    Q[0, 0] += w_travel
    Q[2, 2] += w_travel + w_tyre
    Q[0, 2] -= w_travel
    Q[2, 0] -= w_travel
    return A, B, Q, np.array([[b * b + w_force]]), (row * b).reshape(n, 1)


@pytest.mark.parametrize('lag', [0.0, 0.01])
def test_without_look_ahead_the_feedback_is_python_controls_dlqr(lag):
    A, B, Q, R, N = by_hand(car(), lag)
    sampled = control.c2d(control.ss(A, B, np.eye(A.shape[0]), 0), DT, method='zoh')
    K, _, _ = control.dlqr(sampled.A, sampled.B, Q, R, N)
    design = design_preview_lq(car(), DT, WEIGHTS, 0, lag)
    np.testing.assert_allclose(design.feedback, np.asarray(K).reshape(-1), rtol=1e-6)
    assert design.lookahead_steps == 0


def test_the_cost_is_the_one_written_out():
    _, _, Q, R, N = by_hand(car())
    mine = ride_cost(car(), WEIGHTS)
    for theirs, ours in zip((Q, R, N), mine):
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('lag', [0.0, 0.01])
def test_preview_gains_are_those_of_the_whole_systems_dare(lag):
    steps = 25
    phi, g_u, g_d = sampled_car(car(), DT, lag)
    Q, R, N = ride_cost(car(), WEIGHTS, lagged=bool(lag))
    n = phi.shape[0]
    # the augmented state [x, d_0 .. d_{N-1}]: d shifts one ahead each step, level beyond
    big = np.zeros((n + steps, n + steps))
    big[:n, :n], big[:n, n] = phi, g_d[:, 0]
    big[n:-1, n + 1:] = np.eye(steps - 1)
    big_b = np.vstack([g_u, np.zeros((steps, 1))])
    big_q = np.zeros_like(big)
    big_q[:n, :n] = Q
    big_n = np.vstack([N, np.zeros((steps, 1))])
    P = solve_discrete_are(big, big_b, big_q, R, s=big_n)
    K = np.linalg.solve(R + big_b.T @ P @ big_b, big_b.T @ P @ big + big_n.T).reshape(-1)
    design = design_preview_lq(car(), DT, WEIGHTS, steps, lag)
    np.testing.assert_allclose(design.feedback, K[:n], rtol=1e-6)
    np.testing.assert_allclose(design.preview, K[n:], rtol=1e-6, atol=1e-9 * abs(K[n]))


def test_the_sampled_car_is_the_plants_exact_step_above_the_road():
    rng = np.random.default_rng(3)
    road = np.cumsum(rng.normal(0, 1e-3, 300))
    forces = rng.normal(0, 200, 300)
    exact = discretize(quarter_car(car()), DT)
    phi, g_u, g_d = sampled_car(car(), DT)
    x = np.zeros(4)
    relative = x - road[0] * np.array([1, 0, 1, 0])
    for k in range(299):
        x = exact.step(x, forces[k], road[k], road[k + 1])
        relative = phi @ relative + g_u[:, 0] * forces[k] + g_d[:, 0] * (road[k + 1] - road[k])
        np.testing.assert_allclose(relative, x - road[k + 1] * np.array([1, 0, 1, 0]),
                                   atol=1e-12)


def _ride_on_a_bump(design, steps):
    """Sum of the per-step cost over a 5 cm, 0.5 s bump, the wheel seeing ``steps`` ahead."""
    t = np.arange(0, 3.0, DT)
    road = np.where((t > 1) & (t < 1.5), 0.025 * (1 - np.cos(2 * np.pi * (t - 1) / 0.5)), 0)
    road = np.concatenate([road, np.zeros(steps + 1)])
    exact = discretize(quarter_car(car()), DT)
    Q, R, N = ride_cost(car(), WEIGHTS)
    x, cost = np.zeros(4), 0.0
    for k in range(t.size):
        u = design.force(x, road[k], road[k + 1:k + 1 + steps])
        relative = x - road[k] * np.array([1, 0, 1, 0])
        cost += relative @ Q @ relative + 2 * relative @ N[:, 0] * u + R[0, 0] * u * u
        x = exact.step(x, u, road[k], road[k + 1])
    return cost


def test_looking_ahead_rides_the_bump_better():
    steps = int(0.2 / DT)
    blind = _ride_on_a_bump(design_preview_lq(car(), DT, WEIGHTS, 0), 0)
    seeing = _ride_on_a_bump(design_preview_lq(car(), DT, WEIGHTS, steps), steps)
    assert seeing < 0.8 * blind


def test_the_force_is_the_feedback_and_the_preview_of_the_increments():
    design = design_preview_lq(car(), DT, WEIGHTS, 3)
    state, road = np.array([0.03, 0.1, 0.02, -0.2]), [0.01, 0.015, 0.02, 0.04]
    relative = state - road[0] * np.array([1, 0, 1, 0])
    expected = -design.feedback @ relative - design.preview @ np.diff(road)
    assert design.force(state, road[0], road[1:]) == pytest.approx(expected, rel=1e-12)
    # fewer heights than it looks ahead: the road is level beyond the last one
    short = -design.feedback @ relative - design.preview[:1] @ np.diff(road[:2])
    assert design.force(state, road[0], road[1:2]) == pytest.approx(short, rel=1e-12)


@pytest.mark.parametrize('weights, named', [((1.0, -2.0, 1e-6), '-2.0'),
                                            ((1.0, 2.0), '[1.0, 2.0]'),
                                            ((1.0, float('nan'), 1.0), 'nan')])
def test_bad_ride_weights_are_refused_naming_them(weights, named):
    with pytest.raises(ValueError, match='ride_weights') as error:
        design_preview_lq(car(), DT, weights, 5)
    assert named in str(error.value) and '>= 0' in str(error.value)


def test_a_negative_look_ahead_is_refused():
    with pytest.raises(ValueError, match=r'lookahead_steps = -1 must be an integer >= 0'):
        design_preview_lq(car(), DT, WEIGHTS, -1)
