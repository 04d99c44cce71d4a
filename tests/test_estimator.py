"""The steady-state Kalman filter against independent computations: the tests' own exact step
(support/reference_model.py, closed form with A^-1, not the estimator's augmented expm), their own
sensor equations, the road model's step noise by quadrature, scipy's Riccati solver, and
simulated episodes with and without noise."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import solve_discrete_are, solve_discrete_lyapunov
from support.reference_model import TABLE1, ExactStep, closed_loop_trajectory, state_space

from qc_controller.estimator import (
    DEFAULT_ROAD_CORNER,
    SteadyStateKalman,
    design_estimator,
    estimate_fields,
)
from qc_controller.lqr import lqr_gains
from qc_model.conventions import StateConvention
from qc_model.vehicle import vehicle_preset
from qc_road import iso8608
from qc_road.iso8608 import road_rate_intensity
from qc_road.profiles import RoadProfile

DT = 1e-3  # [s]
SPEED = 20.0  # [m/s]
N_MIN, N0, CLASS_C = 0.011, 0.1, 256e-6  # ISO 8608 [cycles/m], [cycles/m], Gd(n0) [m^3]
# zr' = -a zr + w with a = 2 pi n_min v and w of two-sided intensity W = 2 pi^2 Gd(n0) n0^2 v
# has the one-sided spatial PSD Gd(n0) n0^2 / (n^2 + n_min^2): ISO 8608 above n_min.
CLASS_C_W = 2.0 * math.pi ** 2 * CLASS_C * N0 ** 2 * SPEED  # [m^2/s]
CORNER = 2.0 * math.pi * N_MIN * SPEED  # [rad/s]
NOISE = np.array([0.05, 0.05, 5e-4])  # [m/s^2, m/s^2, m]
LQR_GAINS = lqr_gains(vehicle_preset('table1'), [1000.0] * 4, 1e-4, StateConvention.DEFLECTION)
T = np.array([[1.0, 0.0, -1.0, 0.0],   # x_d = T x - e3 zr
              [0.0, 1.0, 0.0, 0.0],
              [0.0, 0.0, 1.0, 0.0],
              [0.0, 0.0, 0.0, 1.0]])
E3 = np.array([0.0, 0.0, 1.0, 0.0])


def car():
    return vehicle_preset('table1')


def reference_design(dt, process_noise, noise, corner):
    """Phi_a, Gamma_a, G_a, C_a, D_a, R and the step noise variance q built here: the
    deflection-coordinate step from the absolute closed-form step, the sensors written out from
    the equations of motion, q by quadrature of the shaping filter's impulse response."""
    A, B, E = state_space(**TABLE1)
    step = ExactStep(A, B, E, dt)
    T_inv = np.linalg.inv(T)
    # x_{k+1} = phi x_k + psi0 (B f + E0 zr_k + E1 s) + psi1 E0 s, zr_{k+1} = zr_k + dt s, and
    # x = T^-1 (x_d + e3 zr): collect the x_d, f, zr_k and s terms of x_d,{k+1}.
    phi = T @ step.phi @ T_inv
    gamma_f = T @ step.psi0 @ step.B
    gamma_s = T @ (step.psi0 @ step.E1 + step.psi1 @ step.E0) - dt * E3
    height = T @ step.phi @ T_inv @ E3 + T @ step.psi0 @ step.E0 - E3
    np.testing.assert_allclose(height, 0.0, atol=1e-12)  # the road height drops out
    # Road: zr_{k+1} = alpha zr_k + w_k, w_k = int_0^dt e^{-a (dt - t)} w(t) dt, so
    # Var w_k = W int_0^dt e^{-2 a t} dt; the plant's rate over the step is
    # s_k = (zr_{k+1} - zr_k) / dt = ((alpha - 1) zr_k + w_k) / dt.
    alpha = math.exp(-corner * dt)
    q = process_noise * quad(lambda t: math.exp(-2.0 * corner * t), 0.0, dt, epsabs=0,
                             epsrel=1e-13)[0]
    # xi = [travel, z1', tyre, z2', s_{k-1}, zr_k]
    phi_a = np.zeros((6, 6))
    phi_a[:4, :4] = phi
    phi_a[:4, 5] = gamma_s * (alpha - 1.0) / dt
    phi_a[4, 5] = (alpha - 1.0) / dt
    phi_a[5, 5] = alpha
    g_a = np.concatenate([gamma_s / dt, [1.0 / dt, 1.0]])
    m1, m2, k1, k2, b1, b2 = (TABLE1[n] for n in ('m1', 'm2', 'k1', 'k2', 'b1', 'b2'))
    # Forces on the body and the wheel (actuator between them, up on the body):
    # z1'' = (-k1 travel - b1 (z1' - z2') + f) / m1,
    # z2'' = (k1 travel + b1 (z1' - z2') - k2 tyre - b2 (z2' - s) - f) / m2; no sensor sees zr.
    C = np.array([[-k1 / m1, -b1 / m1, 0.0, b1 / m1, 0.0, 0.0],
                  [k1 / m2, b1 / m2, -k2 / m2, -(b1 + b2) / m2, b2 / m2, 0.0],
                  [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
    D = np.array([1.0 / m1, -1.0 / m2, 0.0])
    return (phi_a, np.concatenate([gamma_f, [0.0, 0.0]]), g_a, C, D,
            np.diag(np.asarray(noise) ** 2), q)


def scaled(P, reference):
    """P in units of the reference's standard deviations (a correlation-like matrix), so one
    tolerance fits states whose variances differ by ten orders of magnitude."""
    s = np.sqrt(np.diag(reference))
    return P / np.outer(s, s)


def test_road_model_constants_are_iso_8608():
    assert DEFAULT_ROAD_CORNER == pytest.approx(CORNER, rel=1e-15)
    assert road_rate_intensity('C', SPEED) == pytest.approx(CLASS_C_W, rel=1e-12)
    # The model's stationary road height variance W / (2 a) is the integral of its spatial PSD
    # Gd(n0) n0^2 / (n^2 + n_min^2) over n in [0, inf).
    variance = quad(lambda n: CLASS_C * N0 ** 2 / (n ** 2 + N_MIN ** 2), 0.0, np.inf)[0]
    assert CLASS_C_W / (2.0 * CORNER) == pytest.approx(variance, rel=1e-9)
    # and the filter's discrete road holds that variance: q / (1 - alpha^2)
    design = design_estimator(car(), DT, CLASS_C_W, NOISE, CORNER)
    alpha = design.phi[5, 5]
    assert design.process_covariance[5, 5] / (1.0 - alpha ** 2) == pytest.approx(variance,
                                                                                 rel=1e-9)


@pytest.mark.parametrize('dt', [1e-3, 5e-3])
def test_design_solves_the_discrete_riccati_equation(dt):
    design = design_estimator(car(), dt, CLASS_C_W, NOISE, CORNER)
    phi_a, gamma_a, g_a, C, D, R, q = reference_design(dt, CLASS_C_W, NOISE, CORNER)
    np.testing.assert_allclose(design.phi, phi_a, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(design.gamma_force, gamma_a, rtol=1e-9, atol=1e-16)
    np.testing.assert_allclose(design.output, C, rtol=1e-12)
    np.testing.assert_allclose(design.output_force, D, rtol=1e-12)
    Q = q * np.outer(g_a, g_a)
    np.testing.assert_allclose(design.process_covariance, Q, rtol=1e-9, atol=1e-18)
    P = solve_discrete_are(phi_a.T, C.T, Q, R)
    np.testing.assert_allclose(scaled(design.predicted_covariance, P), scaled(P, P), rtol=0,
                               atol=1e-9)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    P_f = P - M @ C @ P
    np.testing.assert_allclose(scaled(design.filtered_covariance, P_f), scaled(P_f, P_f), rtol=0,
                               atol=1e-9)
    gain_scale = np.sqrt(np.diag(R))[None, :] / np.sqrt(np.diag(P))[:, None]
    np.testing.assert_allclose(design.innovation_gain * gain_scale, M * gain_scale, rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(design.estimate_std(), np.sqrt(np.diag(P_f))[:4], rtol=1e-9)


def unobservable_modes(phi_a, C, R, scale):
    """The modes of (phi_a, C) that no sensor sees, by PBH ([mode I - Phi_a; C] loses rank),
    with the states in units of ``scale`` and the sensors in units of their noise."""
    S = np.diag(scale)
    phi_s = np.linalg.solve(S, phi_a @ S)
    C_s = (C @ S) / np.sqrt(np.diag(R))[:, None]
    modes = []
    for mode in np.linalg.eigvals(phi_s):
        pbh = np.vstack([mode * np.eye(phi_s.shape[0]) - phi_s, C_s])
        if np.linalg.svd(pbh, compute_uv=False)[-1] < 1e-9:
            modes.append(mode)
    return modes


def test_pair_is_observable_with_a_stationary_road_and_not_detectable_without():
    phi_a, _, g_a, C, _, R, q = reference_design(DT, CLASS_C_W, NOISE, CORNER)
    scale = np.sqrt(np.diag(solve_discrete_are(phi_a.T, C.T, q * np.outer(g_a, g_a), R)))
    assert unobservable_modes(phi_a, C, R, scale) == []
    # The filter forgets any error in seconds, not the ~45 s of a white road rate.
    design = design_estimator(car(), DT, CLASS_C_W, NOISE, CORNER)
    poles = np.linalg.eigvals((np.eye(6) - design.innovation_gain @ design.output) @ design.phi)
    slowest = -DT / math.log(np.abs(poles).max())
    assert 5.0 < slowest < 10.0, slowest
    # With a = 0 the road height is a random walk (a mode at 1) that no sensor sees.
    walk, _, _, C0, _, _, _ = reference_design(DT, CLASS_C_W, NOISE, 0.0)
    modes = unobservable_modes(walk, C0, R, scale)
    assert len(modes) == 1 and modes[0] == pytest.approx(1.0, abs=1e-12)
    # In absolute coordinates ([z1, z1', z2, z2', zr], the road rate as the input), raising car
    # and road together is a mode at 1 that no sensor sees: absolute heights stay unobservable.
    A, B, E = state_space(**TABLE1)
    common = np.array([1.0, 0.0, 1.0, 0.0, 1.0])
    np.testing.assert_allclose(A @ common[:4] + E[:, 0] * common[4], 0.0, atol=1e-9)  # at rest
    accelerations = np.column_stack([A, E[:, 0]])[[1, 3]]
    np.testing.assert_allclose(accelerations @ common, 0.0, atol=1e-9)
    assert common[0] - common[2] == 0.0  # nor the deflection sensor


def sensors(A, B, E, x, previous_force, road, previous_rate):
    """y_k from the absolute state: left-limit accelerations (the last step's force and road
    rate) and the suspension deflection."""
    rate = A @ x + B[:, 0] * previous_force + E[:, 0] * road + E[:, 1] * previous_rate
    return np.array([rate[1], rate[3], x[0] - x[2]])


def simulate(road, force_law, kalman, noise_std=None, seed=0):
    """Run the true car (absolute coordinates, the tests' exact step) over the road heights
    ``road`` [m] with sensors, the filter and a force law ``f(x_d_true, xi_estimate)``; returns
    the true ``xi`` [travel, z1', tyre, z2', s_{k-1}, zr_k], the estimates and the forces."""
    A, B, E = state_space(**TABLE1)
    step = ExactStep(A, B, E, DT)
    n = road.size
    noise = (np.zeros((n, 3)) if noise_std is None
             else np.random.default_rng(seed).normal(size=(n, 3)) * noise_std)
    rates = np.append(np.diff(road) / DT, 0.0)
    truth, estimates, forces = np.empty((n, 6)), np.empty((n, 6)), np.empty(n)
    x, force, previous_rate = np.zeros(4), 0.0, 0.0
    kalman.reset()
    for k in range(n):
        y = sensors(A, B, E, x, force, road[k], previous_rate) + noise[k]
        estimate = kalman.update(y, force)
        truth[k] = (x[0] - x[2], x[1], x[2] - road[k], x[3], previous_rate, road[k])
        estimates[k] = estimate
        force = float(force_law(truth[k, :4], estimate))
        forces[k] = force
        if k + 1 < n:
            x = step(x, force, road[k], road[k + 1])
        previous_rate = rates[k]
    return truth, estimates, forces


def passive(x_d, estimate):
    return 0.0


def lqr_on_truth(x_d, estimate):
    return -LQR_GAINS @ x_d


def lqg(x_d, estimate):
    return -LQR_GAINS @ estimate[:4]


@pytest.mark.parametrize('force_law', [passive, lqr_on_truth], ids=['passive', 'lqr'])
def test_noise_free_estimate_converges_after_a_pothole(force_law):
    """The deflection states converge; the road height estimate, a guess from the road model's
    stationarity, follows the step and then decays back to 0 (where the model expects a road)."""
    t = np.arange(0.0, 4.0 + DT / 2, DT)
    road, _ = RoadProfile('pothole', amplitude=0.1, start_time=0.5).sample(t)
    kalman = SteadyStateKalman(design_estimator(car(), DT, CLASS_C_W, NOISE, CORNER))
    truth, estimates, forces = simulate(road, force_law, kalman)
    if force_law is lqr_on_truth:  # the loop really pushed, as the tests' reference loop does
        reference, reference_forces = closed_loop_trajectory(road, LQR_GAINS, 'deflection', DT)
        np.testing.assert_allclose(forces, reference_forces, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(truth[:, 1], reference[:, 1], rtol=1e-9, atol=1e-12)
        assert np.abs(forces).max() > 100.0
    error = np.abs(estimates - truth)[:, :4]
    span = np.ptp(truth[:, :4], axis=0)
    after = t >= 2.5  # 2 s after the step
    worst = error[after].max(axis=0) / span
    assert (worst < 0.01).all(), worst
    # the wheel's left-limit acceleration saw the step's 100 m/s road rate: the filter knew it
    k = np.argmax(road > 0.0)
    assert truth[k, 4] == pytest.approx(100.0) and estimates[k, 4] == pytest.approx(100.0, rel=0.05)
    # the road height estimate took the step, then leaks back towards 0 (true height 0.1 m)
    road_estimate = estimates[:, 5]
    assert road_estimate[k:k + 100].max() > 0.05
    assert abs(road_estimate[-1]) < 0.5 * road_estimate[k:k + 100].max()


def class_c_road(duration, seed):
    t = np.arange(0.0, duration + DT / 2, DT)
    profile = RoadProfile('iso8608', start_time=0.0, iso_class='C', speed=SPEED, seed=seed)
    # in chunks: a sample is a sum over ~1400 sinusoids
    return np.concatenate([profile.sample(chunk)[0] for chunk in np.array_split(t, 20)])


def class_c_design():
    """The filter with its road model set from class C and SPEED."""
    return design_estimator(car(), DT, road_rate_intensity('C', SPEED), NOISE,
                            2.0 * math.pi * N_MIN * SPEED)


def test_class_c_road_errors_match_the_predicted_covariance():
    """Closed loop (u = -K xi_{k|k}, LQG) on an ISO 8608 class C road with sensor noise, the
    filter's road model set from the class and speed: the RMS error of travel, tyre deflection
    and the rates relative to each other is within 25 % of the filter's prediction.

    Those are tight from run to run. The body and wheel rate errors themselves are mostly one
    slow common drift (correlation 0.96, correlation time ~5 s, driven mostly by accelerometer
    noise), so one 38 s window holds only a few independent samples of it: over 40 road and
    noise seeds their ratio spreads from 0.55 to 1.16 (5 to 95 %) around 0.87 to 0.88, the
    steady state the next test computes. They are held to 25 % over 600 s, over DDS, in
    test_estimator_dds.py.
    """
    design = class_c_design()
    road = class_c_road(40.0, seed=7)
    truth, estimates, forces = simulate(road, lqg, SteadyStateKalman(design), NOISE, seed=11)
    assert np.abs(forces).max() > 100.0
    error = (estimates - truth)[int(2.0 / DT):, :5]  # after a 2 s burn-in
    ratio = (np.sqrt(np.mean(error[:, :4] ** 2, axis=0)) / design.estimate_std())[[0, 2]]
    assert ((0.75 < ratio) & (ratio < 1.25)).all(), ratio  # travel, tyre deflection
    P_f = design.filtered_covariance[:5, :5]
    for combination in ([0.0, 1.0, 0.0, -1.0, 0.0],   # z1' - z2', the travel rate
                        [0.0, 0.0, 0.0, 1.0, -1.0]):  # z2' - s_{k-1}, the wheel on the road
        w = np.array(combination)
        relative = np.sqrt(np.mean((error @ w) ** 2) / (w @ P_f @ w))
        assert 0.75 < relative < 1.25, (combination, relative)


def test_class_c_steady_state_error_matches_the_predicted_covariance():
    """The long-run error variance on the generated class C road, seed-free: the road's
    sinusoids (phases do not change their variance) through the error's frequency response,
    plus the sensor noise through the error dynamics (a Lyapunov equation). The plant is the
    tests' own; the filter is the design's gain.

    The rates come out at 0.88 of the prediction, not 1: of the predicted body rate variance,
    73 % is sensor noise and 27 % the model road, and most of that (24 % of the total) is the
    model road's content below n_min, which the generated road does not have.
    """
    design = class_c_design()
    phi_a, _, g_a, C, _, R, _ = reference_design(DT, road_rate_intensity('C', SPEED), NOISE,
                                                 2.0 * math.pi * N_MIN * SPEED)
    M = design.innovation_gain
    error_step = (np.eye(6) - M @ C) @ phi_a  # e_k = error_step e_{k-1} + (road) + M v_k
    variance = np.diag(solve_discrete_lyapunov(error_step, M @ R @ M.T))[:4].copy()
    n, amplitude, _ = iso8608.road_components('C', 1, *iso8608.BAND)
    gamma_s = g_a[:4] * DT
    for frequency, height in zip(n * SPEED, amplitude):
        z = np.exp(2j * math.pi * frequency * DT)  # zr_k = height z^k
        x_d = np.linalg.solve(z * np.eye(4) - phi_a[:4, :4], gamma_s * (z - 1.0) / DT)
        truth = np.append(x_d, (1.0 - 1.0 / z) / DT)  # [x_d, s_{k-1}] per m of road
        estimate = np.linalg.solve(z * np.eye(6) - error_step, z * M @ (C[:, :5] @ truth))
        variance += height ** 2 / 2.0 * np.abs(estimate[:4] - truth[:4]) ** 2
    ratio = np.sqrt(variance) / design.estimate_std()
    np.testing.assert_allclose(ratio[[0, 2]], 1.0, atol=0.01)
    assert ((0.75 < ratio) & (ratio < 1.25)).all(), ratio
    np.testing.assert_allclose(ratio[[1, 3]], [0.877, 0.883], atol=0.005)


def test_update_follows_the_documented_recursion_and_reset():
    design = design_estimator(car(), DT, CLASS_C_W, NOISE)
    kalman = SteadyStateKalman(design)
    rng = np.random.default_rng(2)
    ys, fs = rng.normal(size=(3, 3)) * [1.0, 10.0, 0.01], rng.normal(size=3) * 500.0
    M, C, D = design.innovation_gain, design.output, design.output_force
    expected = M @ (ys[0] - D * fs[0])
    np.testing.assert_allclose(kalman.update(ys[0], fs[0]), expected, rtol=1e-12)
    for y, f in zip(ys[1:], fs[1:]):
        predicted = design.phi @ expected + design.gamma_force * f
        expected = predicted + M @ (y - C @ predicted - D * f)
        np.testing.assert_allclose(kalman.update(y, f), expected, rtol=1e-12)
    kalman.reset()
    np.testing.assert_allclose(kalman.update(ys[0], fs[0]), M @ (ys[0] - D * fs[0]),
                               rtol=1e-12)
    with pytest.raises(ValueError, match='measurement'):
        kalman.update([0.0, float('nan'), 0.0], 0.0)
    with pytest.raises(ValueError, match='measurement'):
        kalman.update([0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match='previous_force'):
        kalman.update([0.0, 0.0, 0.0], float('inf'))


def test_estimate_fields_in_the_state_layout():
    positions, velocities = estimate_fields(np.array([0.01, 0.2, -0.002, 0.1, 0.5, 0.03]))
    assert positions == pytest.approx((0.008, -0.002, 0.0))
    assert velocities == (0.2, 0.1, 0.5)
    assert all(type(v) is float for v in positions + velocities)


@pytest.mark.parametrize('kwargs, match', [
    (dict(sensor_noise=[0.05, 0.05]), r'sensor_noise = \[0.05, 0.05\]'),
    (dict(sensor_noise=[0.05, 0.05, 5e-4, 1.0]), 'sensor_noise'),
    (dict(sensor_noise=[0.05, 0.0, 5e-4]), r'sensor_noise = \[0.05, 0.0, 0.0005\].*> 0'),
    (dict(sensor_noise=[0.05, float('nan'), 5e-4]), r'sensor_noise = \[0.05, nan'),
    (dict(sensor_noise='abc'), "sensor_noise = 'abc'"),
    (dict(process_noise=-1e-3), r'process_noise = -0.001 .*> 0'),
    (dict(process_noise=float('inf')), 'process_noise = inf'),
    (dict(dt=0.0), r'dt = 0.0 .*> 0'),
    (dict(dt=float('nan')), 'dt = nan'),
    (dict(road_corner_frequency=0.0), r'road_corner_frequency = 0.0 .*> 0'),
    (dict(road_corner_frequency=-1.0), r'road_corner_frequency = -1.0 .*> 0'),
    (dict(road_corner_frequency=float('nan')), 'road_corner_frequency = nan'),
])
def test_bad_inputs_are_refused_by_name(kwargs, match):
    values = dict(vehicle=car(), dt=DT, process_noise=CLASS_C_W, sensor_noise=NOISE,
                  road_corner_frequency=CORNER)
    values.update(kwargs)
    with pytest.raises(ValueError, match=match):
        design_estimator(**values)
