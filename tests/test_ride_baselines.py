"""The ride baselines and the pieces around them, each against the tests' own computation.

Hrovat's comfort LQR against a design written here with scipy's CARE solver (and its cost
against solve_lyapunov and solve_ivp); the skyhook gains; ``ExactStep.step_many`` against the
plant's own per-car ``step`` over lift-off episodes; the offline backend with a saturating,
lagging actuator against a 5-state exponential stepped here, and its Wk RMS against scipy's
lsim; the skyhook and comfort-LQR fits against synthetic costs with a known minimum and
against a dense scan with the tests' own model; validation roads and seeds; search-space
bounds and the seed-design refusals; and ``compare`` on hand-built metrics.
"""

from dataclasses import replace
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm, solve_continuous_are, solve_lyapunov
from support.reference_model import GRAVITY, TABLE1, second_order, state_space
from support.reference_model import ExactStep as ReferenceStep
from support.ride import body_acceleration, wk_rms

from qc_controller.lqr import comfort_lqr_gains, skyhook_gains
from qc_model.exact_step import ActuatorTyreOptions, ExactStep
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.baselines.comfort_lqr import COMFORT_LQR_GRID, fit_comfort_lqr
from qc_tuner.baselines.skyhook import fit_skyhook, skyhook_upper
from qc_tuner.comparison import compare
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.objectives import METRICS, Objective
from qc_tuner.offline import (
    modelled_offline,
    offline_design_cost,
    offline_metrics,
    passive_metrics,
    simulate,
)
from qc_tuner.samplers.pso import PAPER_LOWER, PAPER_UPPER, PsoSettings
from qc_tuner.spaces import default_bounds, gains_of
from qc_tuner.study import TuningSettings
from qc_tuner.validation import check_validation_seeds, validation_roads

CAR = vehicle_preset('table1')
MODEL = quarter_car(CAR)
K_LQR = np.array([291.6164657905, 2918.832201005, -21633.33028233, -1884.789136115])
STATIC_LOAD = (TABLE1['m1'] + TABLE1['m2']) * GRAVITY

# ---------------------------------------------------------------------------------------------
# the tests' own comfort LQR: deflection model from the reference model, z1'' from M, C, K
T = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
              [0.0, 0.0, 0.0, 1.0]])
T_INV = np.linalg.inv(T)
_A, _B, _E = state_space(**TABLE1)
A_D, B_D = T @ _A @ T_INV, T @ _B
_M, _C, _K, _F_U, _, _ = second_order(**TABLE1)
_M_INV = np.linalg.inv(_M)
# z1'' = -(M^-1 K)[0] q - (M^-1 C)[0] q' + (M^-1 F_u)[0] u, in x_abs = [z1, z1', z2, z2'] ...
_ACC_ABS = np.array([-(_M_INV @ _K)[0, 0], -(_M_INV @ _C)[0, 0], -(_M_INV @ _K)[0, 1],
                     -(_M_INV @ _C)[0, 1]])
ACC_ROW = (_ACC_ABS @ T_INV).reshape(1, 4)  # ... and in x_d (the road drops out: k1 - k1 = 0)
ACC_FORCE = float((_M_INV @ _F_U)[0])


def comfort_weights(rho1, rho2, r):
    """Q, R, N of int z1''^2 + rho1 x1^2 + rho2 x3^2 + r u^2 with z1'' = c x + d u."""
    Q = ACC_ROW.T @ ACC_ROW + np.diag([rho1, 0.0, rho2, 0.0])
    R = np.array([[ACC_FORCE ** 2 + r]])
    N = ACC_ROW.T * ACC_FORCE
    return Q, R, N


def my_comfort_lqr(rho1, rho2, r):
    """K (4,) and the Riccati P by scipy's solve_continuous_are with the cross term."""
    Q, R, N = comfort_weights(rho1, rho2, r)
    P = solve_continuous_are(A_D, B_D, Q, R, s=N)
    return np.linalg.solve(R, B_D.T @ P + N.T).ravel(), P


def quadratic_cost(gains, weights):
    """P_K of J = x0' P_K x0 for u = -K x: the closed loop's Lyapunov equation with the
    cross-term cost x'(Q - N K - K'N' + K'RK) x."""
    Q, R, N = comfort_weights(*weights)
    K = np.asarray(gains, dtype=float).reshape(1, 4)
    closed = A_D - B_D @ K
    Q_K = Q - N @ K - K.T @ N.T + K.T @ R @ K
    return solve_lyapunov(closed.T, -Q_K)


WEIGHT_SETS = [(1e4, 1e6, 1e-5), (10.0, 100.0, 0.0), (1e6, 1e8, 1e-7), (1e3, 1e5, 1e-4),
               (3e2, 4e4, 3e-6)]


@pytest.mark.parametrize('weights', WEIGHT_SETS)
def test_comfort_lqr_equals_an_independent_care_design(weights):
    got = comfort_lqr_gains(CAR, *weights)
    expected, _ = my_comfort_lqr(*weights)
    assert got.shape == (4,)
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())
    # the closed loop is stable
    eigenvalues = np.linalg.eigvals(A_D - B_D @ got.reshape(1, 4))
    assert eigenvalues.real.max() < 0.0


@pytest.mark.parametrize('weights', WEIGHT_SETS[:3])
def test_comfort_lqr_minimises_its_cost_against_perturbed_gains(weights):
    gains = comfort_lqr_gains(CAR, *weights)
    _, P = my_comfort_lqr(*weights)
    x0 = np.array([0.05, 0.3, 0.01, -0.5])
    optimal = x0 @ quadratic_cost(gains, weights) @ x0
    assert optimal == pytest.approx(x0 @ P @ x0, rel=1e-8)  # the Riccati cost is reached
    rng = np.random.default_rng(3)
    directions = list(np.eye(4)) + list(rng.normal(size=(6, 4)))
    for direction in directions:
        for sign in (1.0, -1.0):
            perturbed = gains + sign * 0.05 * direction * np.abs(gains)
            if np.linalg.eigvals(A_D - B_D @ perturbed.reshape(1, 4)).real.max() >= 0.0:
                continue  # an unstable loop costs +inf: certainly not lower
            cost = x0 @ quadratic_cost(perturbed, weights) @ x0
            assert cost > optimal * (1.0 + 1e-9), (direction, sign)


def test_comfort_lqr_cost_is_the_integral_of_the_physical_body_acceleration():
    """x0' P x0 against solve_ivp of the closed loop, z1'' taken from M q'' = -C q' - K q + F u
    in absolute coordinates (flat road): the cross-term algebra is what the cost says."""
    rho1, rho2, r = weights = (1e4, 1e6, 1e-5)
    gains = comfort_lqr_gains(CAR, *weights)
    closed = A_D - B_D @ gains.reshape(1, 4)
    x0 = np.array([0.05, 0.3, 0.01, -0.5])

    def rhs(t, y):
        x = y[:4]
        u = -gains @ x
        absolute = T_INV @ x  # zr = 0
        q, q_rate = absolute[[0, 2]], absolute[[1, 3]]
        z1_acc = (_M_INV @ (-_C @ q_rate - _K @ q + _F_U * u))[0]
        rate = rho1 * x[0] ** 2 + rho2 * x[2] ** 2 + r * u ** 2 + z1_acc ** 2
        return np.append(closed @ x, rate)

    horizon = 60.0 / -np.linalg.eigvals(closed).real.max()
    sol = solve_ivp(rhs, (0.0, horizon), np.append(x0, 0.0), method='DOP853', rtol=1e-11,
                    atol=1e-14)
    _, P = my_comfort_lqr(*weights)
    assert sol.y[4, -1] == pytest.approx(x0 @ P @ x0, rel=1e-7)


@pytest.mark.parametrize('name', ['travel_weight', 'tyre_weight', 'force_weight'])
@pytest.mark.parametrize('bad', [-1.0, math.nan, math.inf, -math.inf])
def test_comfort_lqr_refuses_a_bad_weight_naming_it(name, bad):
    weights = {'travel_weight': 1e4, 'tyre_weight': 1e6, 'force_weight': 1e-5}
    comfort_lqr_gains(CAR, **weights)  # the good ones are accepted
    with pytest.raises(ValueError, match=name):
        comfort_lqr_gains(CAR, **dict(weights, **{name: bad}))


@pytest.mark.parametrize('c', [0.0, 1.0, 3000.0, 1.5e5])
def test_skyhook_gains_feed_back_the_body_rate_only(c):
    gains = skyhook_gains(c)
    assert np.array_equal(np.asarray(gains, dtype=float), [0.0, c, 0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# ExactStep.step_many against p separate ExactStep.step calls

STEP_DT = 0.002
STRONG_GAINS = np.array([[0.0, 0.0, 0.0, 0.0], K_LQR, [0.0, 5000.0, 0.0, 0.0],
                         [2000.0, 3000.0, -30000.0, -1500.0], [0.0, 20000.0, 0.0, 0.0]])


def _many_against_single(options, gains=STRONG_GAINS, steps=600):
    """Max |state difference| of step_many against per-car step, the time each car flew and
    how many commands exceeded 1500 N; road: a 0.1 m drop at 0.1 s."""
    stepper = ExactStep(MODEL, CAR, STEP_DT, options)
    time = np.arange(steps + 1) * STEP_DT
    road = np.where(time >= 0.1, -0.1, 0.0)
    p = len(gains)
    states, applied = np.zeros((4, p)), np.zeros(p)
    singles, single_applied = [np.zeros(4) for _ in range(p)], [0.0] * p
    worst, worst_force, airborne, saturated = 0.0, 0.0, np.zeros(p), 0
    for k in range(steps):
        commands = -np.einsum('pi,ip->p', gains, states)
        states, applied = stepper.step_many(states, applied, commands, road[k], road[k + 1])
        for j in range(p):
            u = -float(gains[j] @ singles[j])
            saturated += abs(u) > 1500.0
            one = stepper.step(singles[j], single_applied[j], u, road[k], road[k + 1])
            singles[j], single_applied[j] = one.state, one.applied_force
            airborne[j] += one.time_airborne
        assert np.all(np.isfinite(states))
        worst = max(worst, float(np.abs(states - np.array(singles).T).max()))
        worst_force = max(worst_force, float(np.abs(np.asarray(applied)
                                                    - np.array(single_applied)).max()))
    return worst, worst_force, airborne, saturated


@pytest.mark.parametrize('options', [ActuatorTyreOptions(1500.0, 0.01),
                                     ActuatorTyreOptions(tire_lift_off=True),
                                     ActuatorTyreOptions(1500.0, 0.01, True)],
                         ids=['limit+lag', 'lift-off', 'all'])
def test_step_many_equals_the_plants_step_over_lift_off_episodes(options):
    worst, worst_force, airborne, saturated = _many_against_single(options)
    assert worst <= 1e-9
    assert worst_force <= 1e-9 * 1500.0
    if options.tire_lift_off:
        assert np.all(airborne > 0.01), airborne  # every car really flew
    else:
        assert np.all(airborne == 0.0)
    if options.force_limit:
        assert saturated > 0  # the limit was really hit


def test_step_many_with_every_option_off_is_the_plain_step():
    worst, worst_force, airborne, _ = _many_against_single(ActuatorTyreOptions(), steps=300)
    assert worst <= 1e-9 and worst_force <= 1e-9 and np.all(airborne == 0.0)
    # and the plain step is the tests' own exact step
    stepper = ExactStep(MODEL, CAR, STEP_DT)
    reference = ReferenceStep(_A, _B, _E, STEP_DT)
    rng = np.random.default_rng(5)
    states = rng.normal(0.0, 0.05, (4, 3))
    commands = rng.normal(0.0, 500.0, 3)
    following, applied = stepper.step_many(states, np.zeros(3), commands, 0.01, -0.02)
    for j in range(3):
        np.testing.assert_allclose(following[:, j],
                                   reference(states[:, j], commands[j], 0.01, -0.02),
                                   rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(applied, commands)


# ---------------------------------------------------------------------------------------------
# the offline backend with limit, lag and lift-off on a car that never leaves the road

LIMIT, TAU = 2000.0, 0.01
REALISTIC = RealisticSettings(ActuatorTyreOptions(LIMIT, TAU, True))


def five_state_episode(spec, gains):
    """States (n, 4), applied force f(t_k) (n,) and commands (n,) of u = -K x by the tests'
    own exponential of [x, f, c, zr, s] (clip, then tau f' = c - f); no lift-off."""
    dt = spec.dt
    time = np.arange(spec.steps + 1) * dt
    road, _ = spec.road.sample(time)
    M = np.zeros((8, 8))
    M[:4, :4], M[:4, 4], M[:4, 6], M[:4, 7] = _A, _B[:, 0], _E[:, 0], _E[:, 1]
    M[4, 4], M[4, 5], M[6, 7] = -1.0 / TAU, 1.0 / TAU, 1.0
    F = expm(M * dt)[:5]
    K = np.asarray(gains, dtype=float)
    y, ys, commands = np.zeros(5), [], []
    for k in range(spec.steps + 1):
        x = y[:4]
        feedback = x if spec.state_convention == 'absolute' else \
            np.array([x[0] - x[2], x[1], x[2] - road[k], x[3]])
        u = -float(K @ feedback)
        ys.append(y)
        commands.append(u)
        if k < spec.steps:
            c = min(max(u, -LIMIT), LIMIT)
            y = F @ np.concatenate([y, [c, road[k], (road[k + 1] - road[k]) / dt]])
    ys = np.array(ys)
    return time, ys[:, :4], ys[:, 4], np.array(commands)


OFFLINE_CASES = [
    ('absolute', RoadProfile('iso8608'), [3.0 * K_LQR, [0.0] * 4, [0.0, 20000.0, 0.0, 0.0]]),
    ('deflection', RoadProfile('pothole', amplitude=0.045),
     [[30000.0, 8000.0, 20000.0, 0.0], list(my_comfort_lqr(1e4, 1e6, 1e-5)[0])]),
]


@pytest.mark.parametrize('convention, road, gains', OFFLINE_CASES, ids=['absolute', 'deflection'])
def test_offline_simulate_with_limit_lag_and_lift_off_equals_a_five_state_model(
        convention, road, gains):
    spec = EpisodeSpec(road=road, state_convention=convention, realistic=REALISTIC)
    assert modelled_offline(spec)
    episodes = simulate(spec, gains)
    metrics = offline_metrics(spec, gains)
    saturated = 0
    for j, K in enumerate(gains):
        time, states, applied, commands = five_state_episode(spec, K)
        road_height, road_rate = spec.road.sample(time)
        # the wheel never leaves the road here (so the test's model needs no lift-off) ...
        load = STATIC_LOAD + TABLE1['k2'] * (road_height - states[:, 2]) \
            + TABLE1['b2'] * (road_rate - states[:, 3])
        assert load.min() > 0.1 * STATIC_LOAD
        saturated += int(np.sum(np.abs(commands) > LIMIT))
        np.testing.assert_allclose(episodes.states[:, :, j], states, rtol=0, atol=1e-9)
        np.testing.assert_allclose(episodes.force[:, j], commands, rtol=1e-9, atol=1e-6)
        # ... and the Wk RMS of the body moved by the lagged, clipped force is scipy's lsim's
        positions = np.column_stack([states[:, 0], states[:, 2], road_height])
        velocities = np.column_stack([states[:, 1], states[:, 3], road_rate])
        expected = wk_rms(time, body_acceleration(positions, velocities, applied))
        assert metrics['wk_rms'][j] == pytest.approx(expected, rel=1e-6)
        assert metrics['force_peak'][j] == pytest.approx(np.abs(commands).max(), rel=1e-9)
        assert not metrics['diverged'][j]
    assert saturated > 0  # the force limit really clipped


@pytest.mark.parametrize('noise', [dict(noise_std=(0.1, 0.0, 0.0)),
                                   dict(noise_std=(0.0, 0.0, 0.001)),
                                   dict(noise_bias=(0.0, 0.05, 0.0))])
def test_offline_backend_refuses_a_car_with_sensor_noise(noise):
    spec = EpisodeSpec(road=RoadProfile('bump'),
                       realistic=RealisticSettings(ActuatorTyreOptions(LIMIT, TAU), **noise))
    assert modelled_offline(spec) is False
    with pytest.raises(ValueError):
        simulate(spec, [K_LQR])
    assert modelled_offline(replace(spec, realistic=REALISTIC)) is True


# ---------------------------------------------------------------------------------------------
# the fits against synthetic costs with a known minimum

def _check_design(design):
    gains, convention = design
    assert convention == 'deflection'
    gains = np.asarray(gains, dtype=float)
    assert gains.shape == (4,)
    return gains


def skyhook_cost(target):
    def cost(designs):
        out = []
        for design in designs:
            gains = _check_design(design)
            assert gains[0] == gains[2] == gains[3] == 0.0 and gains[1] > 0.0
            out.append((math.log10(gains[1]) - math.log10(target)) ** 2)
        return out
    return cost


@pytest.mark.parametrize('lower, upper, points', [(10.0, 1e6, 16), (100.0, 2e5, 8)])
def test_fit_skyhook_finds_a_known_minimum_within_the_grids_resolution(lower, upper, points):
    fit = fit_skyhook(skyhook_cost(3000.0), lower, upper, points=points)
    c = fit['parameters']['damping']
    coarse = math.log10(upper / lower) / (points - 1)  # coarse grid step, decades
    finer = 2.0 * coarse / (points - 1)                 # the finer grid's step
    error = abs(math.log10(c) - math.log10(3000.0))
    assert error <= finer / 2.0 + 1e-12
    assert lower <= c <= upper
    assert fit['gains'] == pytest.approx([0.0, c, 0.0, 0.0], rel=1e-15)
    assert fit['state_convention'] == 'deflection'
    assert fit['cost'] == pytest.approx(error ** 2, rel=1e-9, abs=1e-15)


def test_fit_skyhook_with_the_minimum_beyond_a_bound_ends_on_it():
    assert fit_skyhook(skyhook_cost(1e7), 10.0, 1e5)['parameters']['damping'] == \
        pytest.approx(1e5, rel=1e-12)
    assert fit_skyhook(skyhook_cost(1.0), 10.0, 1e5)['parameters']['damping'] == \
        pytest.approx(10.0, rel=1e-12)


@pytest.mark.parametrize('lower, upper', [(0.0, 1e3), (-10.0, 1e3), (1e3, 1e2), (1e3, 1e3),
                                          (10.0, math.inf), (math.nan, 1e3)])
def test_fit_skyhook_refuses_bad_bounds(lower, upper):
    with pytest.raises(ValueError, match='lower'):
        fit_skyhook(skyhook_cost(3000.0), lower, upper)


def recovered_weights(gains):
    """rho1, rho2, r that give ``gains`` by inverse LQR: given K, the Riccati equation
    A'P + PA - K'RK + Q = 0 and B'P + N' = RK are linear in (P, rho1, rho2, r); least squares."""
    K = np.asarray(gains, dtype=float).reshape(1, 4)
    upper = np.triu_indices(4)
    columns = []
    for i, j in zip(*upper):
        P = np.zeros((4, 4))
        P[i, j] = P[j, i] = 1.0
        columns.append(np.concatenate([(A_D.T @ P + P @ A_D)[upper], (B_D.T @ P).ravel()]))
    for index in (0, 2):
        D = np.zeros((4, 4))
        D[index, index] = 1.0
        columns.append(np.concatenate([D[upper], np.zeros(4)]))
    columns.append(np.concatenate([(-K.T @ K)[upper], -K.ravel()]))
    matrix = np.column_stack(columns)
    d, c = ACC_FORCE, ACC_ROW
    rhs = -np.concatenate([(-d * d * K.T @ K + c.T @ c)[upper], (-d * d * K + d * c).ravel()])
    scale = np.abs(matrix).max(axis=0)
    solution = np.linalg.lstsq(matrix / scale, rhs, rcond=None)[0] / scale
    return solution[10:]


def test_inverse_lqr_of_the_tests_own_design_recovers_its_weights():
    for weights in [(1e4, 1e6, 1e-5), (3e2, 4e4, 3e-6), (1e6, 1e8, 1e-6)]:
        np.testing.assert_allclose(recovered_weights(my_comfort_lqr(*weights)[0]), weights,
                                   rtol=1e-6)


def test_fit_comfort_lqr_finds_a_known_minimum_within_the_grids_resolution():
    target = np.array([3.9, 4.6, -5.8])  # log10 rho1, rho2, r: off the coarse grid

    def cost(designs):
        out = []
        for design in designs:
            weights = recovered_weights(_check_design(design))
            out.append(float(np.sum((np.log10(weights) - target) ** 2)))
        return out

    fit = fit_comfort_lqr(CAR, cost)
    assert fit['state_convention'] == 'deflection'
    logs = np.log10([fit['parameters'][name] for name in COMFORT_LQR_GRID])
    coarse = np.array([(high - low) / 4.0 for low, high in COMFORT_LQR_GRID.values()])
    # the coarse grid's nearest points are 0.4, 0.4, 0.3 decades off; the finer one (a third
    # of the step) must come within half its own step on each axis
    assert np.all(np.abs(logs - target) <= coarse / 6.0 + 1e-6), logs
    expected, _ = my_comfort_lqr(*(10.0 ** logs))
    np.testing.assert_allclose(fit['gains'], expected, rtol=1e-6,
                               atol=1e-6 * np.abs(expected).max())
    assert fit['cost'] == pytest.approx(float(np.sum((logs - target) ** 2)), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# the skyhook fit with the real offline cost against a dense scan with the tests' own model

def skyhook_scan(spec, dampings):
    """Wk RMS and peak travel of the ideal car under u = -c z1' for each c (the tests' own
    exact step, vectorised over c; inf for a diverged loop)."""
    time = np.arange(spec.steps + 1) * spec.dt
    road, road_rate = spec.road.sample(time)
    step = ReferenceStep(_A, _B, _E, spec.dt)
    c = np.asarray(dampings, dtype=float)
    x = np.zeros((4, len(c)))
    states, forces = [], []
    with np.errstate(over='ignore', invalid='ignore'):
        for k in range(len(time)):
            u = -c * x[1]
            states.append(x)
            forces.append(u)
            if k + 1 < len(time):
                slope = (road[k + 1] - road[k]) / spec.dt
                x = (step.phi @ x + step.psi0 @ (np.outer(step.B, u) + (
                    step.E0 * road[k] + step.E1 * slope)[:, None])
                    + (step.psi1 @ (step.E0 * slope))[:, None])
        states, forces = np.array(states), np.array(forces)
        travel = np.abs(states[:, 0] - states[:, 2]).max(axis=0)
    wk = np.full(len(c), np.inf)
    for j in range(len(c)):
        if np.abs(states[:, :, j]).max() <= spec.divergence_limit:
            positions = np.column_stack([states[:, 0, j], states[:, 2, j], road])
            velocities = np.column_stack([states[:, 1, j], states[:, 3, j], road_rate])
            wk[j] = wk_rms(time, body_acceleration(positions, velocities, forces[:, j]))
    return wk, np.where(np.isfinite(wk), travel, np.inf)


def test_fitted_skyhook_is_no_worse_than_a_dense_independent_scan():
    spec = EpisodeSpec(road=RoadProfile('iso8608'))
    passive = {'iso8608': passive_metrics(spec)}
    lower, upper = 100.0, skyhook_upper(spec.vehicle, spec.dt)
    # the default bound keeps a gain margin of 2 to the sampled loop's edge, c = 2 M1 / dt
    assert upper <= spec.vehicle.sprung_mass / spec.dt
    dampings = np.geomspace(lower, upper, 60)
    wk, travel = skyhook_scan(spec, np.concatenate([[0.0], dampings]))
    assert passive['iso8608']['wk_rms'] == pytest.approx(wk[0], rel=1e-6)
    for travel_limit in (0.15, 0.028):  # the second binds: its best c is inside the box
        objective = Objective('ride', travel_limit=travel_limit)
        fit = fit_skyhook(offline_design_cost([spec], objective, passive), lower, upper)
        scan = np.where(travel[1:] <= travel_limit, wk[1:] / wk[0], np.inf)
        assert np.isfinite(scan).any()
        assert fit['cost'] <= 1.01 * scan.min(), (travel_limit, fit, scan.min())
        # and the fit's own cost is what the tests' model says of its damping
        c = fit['parameters']['damping']
        fit_wk, fit_travel = skyhook_scan(spec, [0.0, c])
        assert fit_travel[1] <= travel_limit
        assert fit['cost'] == pytest.approx(fit_wk[1] / fit_wk[0], rel=1e-6)
        if travel_limit < 0.1:
            assert lower * 2 < c < upper / 2


# ---------------------------------------------------------------------------------------------
# validation roads and seeds

def test_validation_roads_vary_each_kind_as_documented(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text('time,height\n0.0,0.0\n1.0,0.02\n2.0,0.0\n')
    base = EpisodeSpec(road=RoadProfile('pothole', amplitude=0.08, seed=1))
    specs = [replace(base, road=replace(base.road, profile=name))
             for name in ('iso8608', 'pothole', 'bump', 'flat')]
    specs.append(replace(base, road=RoadProfile('file', file=str(path))))
    roads = validation_roads(specs, [9001, 9002])
    assert sorted(roads) == sorted(['iso8608_seed9001', 'iso8608_seed9002', 'pothole_x0.8',
                                    'pothole_x1.2', 'bump_x0.8', 'bump_x1.2'])
    for seed in (9001, 9002):
        spec = roads[f'iso8608_seed{seed}']
        assert spec.road == replace(specs[0].road, seed=seed)
        assert replace(spec, road=specs[0].road) == specs[0]  # only the road's seed changed
    for profile, original in (('pothole', specs[1]), ('bump', specs[2])):
        for factor in (0.8, 1.2):
            spec = roads[f'{profile}_x{factor:g}']
            assert spec.road.amplitude == pytest.approx(0.08 * factor, rel=1e-15)
            assert replace(spec.road, amplitude=0.08) == original.road
            assert spec.road.seed == original.road.seed
    assert validation_roads(specs, []) == {}
    assert validation_roads(specs, ()) == {}


def test_validation_seeds_are_checked():
    assert check_validation_seeds([9001, 9002], 1) == ''
    assert check_validation_seeds([], 1) == ''
    reason = check_validation_seeds([9001, 7, 9003], 7)
    assert reason and '7' in reason and 'road.seed = 7' in reason
    reason = check_validation_seeds([9001, 9002, 9001], 1)
    assert reason and '9001' in reason and 'twice' in reason
    for bad in (-1, 1.5, True, '9001'):
        assert check_validation_seeds([bad], 1) != ''


# ---------------------------------------------------------------------------------------------
# search space and seed designs

def test_ride_gain_bounds_scale_with_the_car_and_itse_keeps_the_papers_box():
    stiffer = CAR.with_overrides(suspension_stiffness=2.0 * CAR.suspension_stiffness)
    lower, upper = default_bounds('gains', CAR, 'ride')
    lower2, upper2 = default_bounds('gains', stiffer, 'ride')
    assert upper2[0] == pytest.approx(2.0 * upper[0], rel=1e-12)
    assert lower2[0] == pytest.approx(2.0 * lower[0], rel=1e-12)
    assert upper2[1] == pytest.approx(math.sqrt(2.0) * upper[1], rel=1e-12)  # 2 sqrt(k1 M1)
    assert upper2[2] == pytest.approx(upper[2], rel=1e-12)  # the tyre is the same
    assert all(low < 0.0 < high for low, high in zip(lower, upper))
    for vehicle in (CAR, stiffer):
        lower_itse, upper_itse = default_bounds('gains', vehicle, 'itse')
        assert tuple(lower_itse) == tuple(PAPER_LOWER)
        assert tuple(upper_itse) == tuple(PAPER_UPPER)
    assert tuple(default_bounds('gains')[0]) == tuple(PAPER_LOWER)


def test_comfort_lqr_positions_are_comfort_lqr_gains():
    spec = EpisodeSpec(state_convention='deflection')
    positions = [[4.0, 6.0, -5.0], [2.5, 4.6, -6.5], [1.0, 2.0, -7.0]]
    gains = gains_of('comfort_lqr', positions, spec)
    assert gains.shape == (3, 4)
    for row, logs in zip(gains, positions):
        expected, _ = my_comfort_lqr(*(10.0 ** np.asarray(logs)))
        np.testing.assert_allclose(row, expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())
        np.testing.assert_allclose(row, comfort_lqr_gains(CAR, *(10.0 ** np.asarray(logs))),
                                   rtol=1e-12)


def _settings(search_space, seed_designs, convention='deflection'):
    lower, upper = default_bounds(search_space, CAR, 'ride')
    return TuningSettings(episode=EpisodeSpec(state_convention=convention),
                          pso=PsoSettings(lower=lower, upper=upper, seed=1),
                          search_space=search_space, objective=Objective('ride'),
                          seed_designs=seed_designs)


def test_seed_designs_that_are_not_points_of_the_search_space_are_refused():
    # the good ones are accepted
    _settings('gains', ('skyhook', 'comfort_lqr', 'lqr', 'passive'))
    _settings('comfort_lqr', ('comfort_lqr',))
    _settings('lqr_weights', ('lqr',))
    with pytest.raises(ValueError, match='skyhook'):
        _settings('lqr_weights', ('skyhook',))
    for space in ('gains', 'comfort_lqr'):
        with pytest.raises(ValueError, match="comfort_lqr.*'absolute'"):
            _settings(space, ('comfort_lqr',), convention='absolute')
    with pytest.raises(ValueError, match='hrovat'):
        _settings('gains', ('hrovat',))


# ---------------------------------------------------------------------------------------------
# compare on hand-built metrics

def metrics(wk, travel=0.05, force=500.0):
    values = dict.fromkeys(METRICS, 0.0)
    values.update(itse=1e-3, wk_rms=wk, travel_peak=travel, force_peak=force,
                  tyre_load_rms_ratio=0.2, lift_off_ratio=0.5)
    return values


def test_compare_picks_the_best_feasible_or_overall_baseline():
    objective = Objective('ride', travel_limit=0.1, force_limit=1000.0)
    passive = {'a': metrics(2.0), 'b': metrics(4.0)}

    def roads(wk_a, wk_b, travel=0.05, force=500.0):  # travel broken on road a only
        return {'a': metrics(wk_a, travel, force), 'b': metrics(wk_b, force=force)}

    tuned = roads(1.0, 2.4)                                     # cost mean(0.5, 0.6) = 0.55
    baselines = {'passive': passive,                            # 1
                 'lqr_absolute': roads(1.8, 3.2),               # mean(0.9, 0.8) = 0.85
                 'lqr_deflection': roads(1.6, 2.8),             # mean(0.8, 0.7) = 0.75
                 'skyhook': roads(0.8, 1.6, travel=0.2, force=1500.0),  # 0.4, breaks both
                 'comfort_lqr': roads(1.4, 2.8)}                # mean(0.7, 0.7) = 0.7
    result = compare(objective, tuned, baselines, passive)
    expected_cost = {'tuned': 0.55, 'passive': 1.0, 'lqr_absolute': 0.85,
                     'lqr_deflection': 0.75, 'skyhook': 0.4, 'comfort_lqr': 0.7}
    for name, value in expected_cost.items():
        assert result['cost'][name] == pytest.approx(value, rel=1e-12), name
    assert result['best_lqr'] == 'lqr_deflection'
    assert result['best_baseline'] == 'comfort_lqr'
    assert result['vs_best_baseline_percent'] == pytest.approx(100.0 * (0.55 / 0.7 - 1.0))
    assert result['vs_passive_percent'] == pytest.approx(-45.0)
    assert result['vs_best_lqr_percent'] == pytest.approx(100.0 * (0.55 / 0.75 - 1.0))
    assert result['broken_limits']['skyhook'] == ['force_limit', 'travel_limit']
    assert all(result['broken_limits'][name] == [] for name in expected_cost if
               name != 'skyhook')
    assert result['within_limits']['skyhook'] is False
    assert result['within_limits']['tuned'] is True
    assert result['force_peak']['skyhook'] == 1500.0
    every = compare(objective, tuned, baselines, passive, feasible_only=False)
    assert every['best_baseline'] == 'skyhook'
    assert every['vs_best_baseline_percent'] == pytest.approx(100.0 * (0.55 / 0.4 - 1.0))
    assert every['broken_limits']['skyhook'] == ['force_limit', 'travel_limit']
    # a tuned controller beaten by the best baseline shows a positive change
    losing = compare(objective, roads(1.9, 3.6), baselines, passive)
    assert losing['vs_best_baseline_percent'] == pytest.approx(100.0 * (0.925 / 0.7 - 1.0))
