"""Ride metrics against the standard's own table and closed forms, not against the code."""

import numpy as np
import pytest
from support.reference_model import TABLE1, second_order
from support.ride import ISO_WK_TABLE, iso_wk

from qc_analysis.ride_metrics import (
    body_acceleration,
    dynamic_tire_load,
    ride_metrics,
    vibration_dose_value,
    wk_weighted,
)
from qc_model.vehicle import vehicle_preset


@pytest.mark.parametrize('frequency', sorted(ISO_WK_TABLE))
def test_wk_weighting_of_a_sine_matches_the_iso_table(frequency):
    dt = 0.001
    t = np.arange(0.0, 30.0, dt)
    weighted = wk_weighted(np.sin(2 * np.pi * frequency * t), dt)
    settled = weighted[t >= 15.0]  # past the 0.4 Hz high-pass's transient
    gain = np.sqrt(2.0 * np.mean(settled ** 2))
    # the standard's tolerance on the weighting is well above 2 %
    assert gain == pytest.approx(ISO_WK_TABLE[frequency] / 1000.0, rel=0.02)


def test_wk_refuses_a_bad_sample_time():
    with pytest.raises(ValueError, match='dt = 0'):
        wk_weighted([0.0, 1.0], 0.0)


def test_vdv_of_a_sine_is_its_closed_form():
    # int_0^T (A sin wt)^4 dt = 3 A^4 T / 8 over whole periods
    dt, amplitude, duration = 1e-4, 1.7, 4.0
    t = np.arange(0.0, duration, dt)
    a = amplitude * np.sin(2 * np.pi * 2.0 * t)
    expected = (3.0 * amplitude ** 4 * duration / 8.0) ** 0.25
    assert vibration_dose_value(a, dt) == pytest.approx(expected, rel=1e-6)


def random_states(n, seed=3):
    rng = np.random.default_rng(seed)
    return rng.normal(0, 0.05, (n, 3)), rng.normal(0, 0.5, (n, 3)), rng.normal(0, 500.0, n)


def test_body_acceleration_and_tyre_load_follow_the_equations_of_motion():
    positions, velocities, force = random_states(200)
    M, C, K, F_u, F_r, F_rd = second_order(**TABLE1)
    q = positions[:, :2].T
    q_rate = velocities[:, :2].T
    zr, zr_rate = positions[:, 2], velocities[:, 2]
    q_accel = np.linalg.solve(M, -C @ q_rate - K @ q + np.outer(F_u, force)
                              + np.outer(F_r, zr) + np.outer(F_rd, zr_rate))
    vehicle = vehicle_preset('table1')
    np.testing.assert_allclose(body_acceleration(vehicle, positions, velocities, force),
                               q_accel[0], rtol=1e-12, atol=1e-9)
    # the tyre pushes on the road with k2 (zr - z2) + b2 (zr' - z2') beyond the static load
    expected_load = TABLE1['k2'] * (zr - q[1]) + TABLE1['b2'] * (zr_rate - q_rate[1])
    np.testing.assert_allclose(dynamic_tire_load(vehicle, positions, velocities),
                               expected_load, rtol=1e-12, atol=1e-9)


def test_ride_metrics_summaries():
    positions, velocities, force = random_states(500)
    force[7] = np.nan  # a force not received
    vehicle = vehicle_preset('table1')
    m = ride_metrics(vehicle, 0.001, positions, velocities, force)
    travel = positions[:, 0] - positions[:, 1]
    assert m.rms_suspension_travel == pytest.approx(np.sqrt(np.mean(travel ** 2)))
    assert m.peak_force == pytest.approx(np.nanmax(np.abs(force)))
    static = (TABLE1['m1'] + TABLE1['m2']) * 9.80665
    assert m.dynamic_tire_load_share == pytest.approx(m.rms_dynamic_tire_load / static)
    assert 0 < m.rms_weighted_acceleration < m.rms_body_acceleration


@pytest.mark.parametrize('frequency', sorted(ISO_WK_TABLE))
def test_the_tests_own_wk_filter_matches_the_iso_table(frequency):
    _, response = iso_wk().freqresp([2 * np.pi * frequency])
    assert abs(response[0]) == pytest.approx(ISO_WK_TABLE[frequency] / 1000.0, rel=0.02)


def test_the_acting_force_is_the_clipped_command_through_the_exact_lag():
    from scipy import signal as scipy_signal

    from qc_analysis.ride_metrics import acting_force
    from qc_model.exact_step import ActuatorTyreOptions

    dt, tau, limit = 0.002, 0.03, 400.0
    command = np.random.default_rng(3).normal(0.0, 500.0, 300)
    clipped = np.clip(command, -limit, limit)
    np.testing.assert_array_equal(acting_force(command, dt, None), command)
    np.testing.assert_array_equal(
        acting_force(command, dt, ActuatorTyreOptions(force_limit=limit)), clipped)
    # tau f' = c - f under a zero-order hold of c: scipy's own discretisation of the lag
    lag = scipy_signal.cont2discrete((np.array([[-1.0 / tau]]), np.array([[1.0 / tau]]),
                                      np.array([[1.0]]), np.array([[0.0]])), dt, method='zoh')
    expected = scipy_signal.dlsim(lag, clipped)[1].ravel()
    np.testing.assert_allclose(acting_force(command, dt, ActuatorTyreOptions(limit, tau)),
                               expected, rtol=1e-12, atol=1e-9)
