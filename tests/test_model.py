"""The plant model, its discretisation and the LQR design, against independent computations."""

import control
import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_are
from scipy.signal import cont2discrete
from support.reference_model import TABLE1, ExactStep, state_space

from qc_controller.lqr import lqr_gains
from qc_model.conventions import StateConvention, deflection_coordinates
from qc_model.discretize import discretize
from qc_model.model import quarter_car
from qc_model.vehicle import VehicleParameters, vehicle_preset


def sorted_poles(poles):
    return sorted(np.round(poles, 3), key=lambda p: (p.real, p.imag))


def test_table1_matrices_match_eqs_4_5():
    model = quarter_car(vehicle_preset('table1'))
    A, B, E = state_space(**TABLE1)
    np.testing.assert_allclose(model.A, A, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(model.B, B, rtol=1e-14)
    np.testing.assert_allclose(model.E, E, rtol=1e-14)


def test_table1_poles():
    poles = quarter_car(vehicle_preset('table1')).poles()
    expected = [-13.262 - 56.215j, -13.262 + 56.215j, -0.707 - 7.164j, -0.707 + 7.164j]
    got = sorted(poles, key=lambda p: (round(p.real, 3), p.imag))
    np.testing.assert_allclose(got, expected, atol=6e-4)


def test_paper_as_published_poles_and_actuator():
    model = quarter_car(vehicle_preset('paper_as_published'))
    A, B, _ = state_space(m1=300_000.0, m2=59_000.0, k1=17_000.0, k2=180_000.0, b1=500.0,
                          b2=1_050.0, actuator_on_unsprung=False)
    np.testing.assert_allclose(model.A, A, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(model.B, B, rtol=1e-14)
    got = sorted(model.poles(), key=lambda p: (round(p.real, 4), p.imag))
    expected = [-0.0133 - 1.8286j, -0.0133 + 1.8286j, -0.0007 - 0.2274j, -0.0007 + 0.2274j]
    np.testing.assert_allclose(got, expected, atol=1e-4)


def test_overrides_and_bad_vehicle_values():
    car = vehicle_preset('table1').with_overrides(sprung_mass=400.0)
    assert car.sprung_mass == 400.0 and car.unsprung_mass == 59.0
    with pytest.raises(ValueError, match='sprung_mass'):
        VehicleParameters(0.0, 59.0, 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match='tire_damping'):
        VehicleParameters(1.0, 59.0, 1.0, 1.0, 1.0, float('nan'))
    with pytest.raises(TypeError, match='unknown vehicle parameters'):
        car.with_overrides(mass=1.0)
    with pytest.raises(ValueError, match="allowed: 'paper_as_published', 'table1'"):
        vehicle_preset('sedan')


@pytest.mark.parametrize('dt', [1e-4, 1e-3, 5e-3])
def test_discretisation_matches_zoh_and_closed_form(dt):
    model = quarter_car(vehicle_preset('table1'))
    step = discretize(model, dt)
    A, B, E = state_space(**TABLE1)
    # force column and Phi: scipy's zero-order hold
    phi, gamma_u, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), dt, method='zoh')
    np.testing.assert_allclose(step.phi, phi, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(step.gamma[:, 0], gamma_u[:, 0], rtol=1e-10, atol=1e-18)
    # the whole step, road linear between samples: closed-form integrals with A^-1
    reference = ExactStep(A, B, E, dt)
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = rng.normal(size=4) * [0.05, 0.5, 0.02, 1.0]
        u, zr0, zr1 = rng.normal() * 1e3, rng.normal() * 0.05, rng.normal() * 0.05
        expected = reference(x, u, zr0, zr1)
        np.testing.assert_allclose(step.step(x, u, zr0, zr1), expected, rtol=1e-9,
                                   atol=1e-12 * np.abs(expected).max())


def test_discretisation_is_exact_for_a_ramp_road():
    """A road rising at a constant rate: the step equals the continuous solution at t = dt."""
    model = quarter_car(vehicle_preset('table1'))
    dt, slope = 2e-3, 0.3
    A, B, E = state_space(**TABLE1)
    # augmented continuous system with zr' = slope held: [x, zr, 1]
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4], M[:4, 5] = A, E[:, 0], E[:, 1] * slope
    M[4, 5] = slope
    x0 = np.array([0.01, 0.0, 0.0, 0.1])
    exact = (expm(M * dt) @ np.concatenate([x0, [0.0, 1.0]]))[:4]
    np.testing.assert_allclose(discretize(model, dt).step(x0, 0.0, 0.0, slope * dt), exact,
                               rtol=1e-10)


def test_bad_dt_is_refused():
    model = quarter_car(vehicle_preset('table1'))
    for dt in (0.0, -1e-3, float('nan'), float('inf')):
        with pytest.raises(ValueError, match='dt'):
            discretize(model, dt)


def test_deflection_coordinates_drop_the_road_height():
    model = quarter_car(vehicle_preset('table1'))
    deflection = deflection_coordinates(model)
    np.testing.assert_allclose(deflection.E[:, 0], 0.0, atol=1e-9)
    # same dynamics (similar matrices), and the transform maps trajectories onto each other
    np.testing.assert_allclose(sorted_poles(deflection.poles()), sorted_poles(model.poles()))
    A, B, E = state_space(**TABLE1)
    x = np.array([0.03, -0.2, 0.01, 0.5])
    zr, zr_rate, u = 0.004, 0.3, 120.0
    x_rate = A @ x + B[:, 0] * u + E @ [zr, zr_rate]
    d = np.array([x[0] - x[2], x[1], x[2] - zr, x[3]])
    d_rate = np.array([x_rate[0] - x_rate[2], x_rate[1], x_rate[2] - zr_rate, x_rate[3]])
    np.testing.assert_allclose(
        deflection.A @ d + deflection.B[:, 0] * u + deflection.E @ [zr, zr_rate], d_rate,
        rtol=1e-9, atol=1e-9)


def riccati_gains(A, B, Q, R):
    P = solve_continuous_are(A, B, Q, R)
    return (np.linalg.solve(R, B.T @ P)).reshape(4)


@pytest.mark.parametrize('convention', list(StateConvention))
def test_lqr_gains_match_riccati_solution(convention):
    car = vehicle_preset('table1')
    q, r = [1000.0, 10.0, 5000.0, 1.0], 1e-4
    model = quarter_car(car)
    if convention is StateConvention.DEFLECTION:
        model = deflection_coordinates(model)
    expected = riccati_gains(model.A, model.B, np.diag(q), np.array([[r]]))
    np.testing.assert_allclose(lqr_gains(car, q, r, convention), expected, rtol=1e-7)
    # and python-control's own answer, called directly
    K, _, _ = control.lqr(model.A, model.B, np.diag(q), r)
    np.testing.assert_allclose(lqr_gains(car, q, r, convention), np.ravel(K), rtol=1e-12)
    # the closed loop is stable
    assert (quarter_car(car).closed_loop_poles(
        lqr_gains(car, q, r, StateConvention.ABSOLUTE)).real < 0).all()


def test_lqr_gains_of_the_errata():
    np.testing.assert_allclose(lqr_gains(vehicle_preset('table1'), [1000.0] * 4, 1e-4),
                               [291.6, 2918.8, -21633.0, -1884.8], rtol=2e-4)
    np.testing.assert_allclose(
        lqr_gains(vehicle_preset('paper_as_published'), [1.0, 22.0, 1.0, 7.0], 1e-6 / 122.1343),
        [3690.4, 69383.7, -1579.8, -3488.1], rtol=1e-4)


def test_lqr_refuses_bad_weights():
    car = vehicle_preset('table1')
    with pytest.raises(ValueError, match='lqr_q_diag'):
        lqr_gains(car, [1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match='lqr_q_diag'):
        lqr_gains(car, [1.0, -1.0, 1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match='lqr_r'):
        lqr_gains(car, [1.0] * 4, 0.0)


def test_a_force_road_input_acts_on_the_actuator_channel_and_not_the_tyre():
    vehicle = vehicle_preset('paper_as_published')
    displacement = quarter_car(vehicle)
    force = quarter_car(vehicle, 'force', 2.5)
    np.testing.assert_array_equal(force.A, displacement.A)
    np.testing.assert_allclose(force.E[:, 0], 2.5 * displacement.B[:, 0])
    assert not force.E[:, 1].any()
    with pytest.raises(ValueError, match="road_input = 'torque' is not allowed"):
        quarter_car(vehicle, 'torque')
