"""The plant's exact step with the realistic options, on its own, against integrations written
here: the ideal step unchanged, the 5-state actuator model by its own matrix exponential, and
lift-off by scipy's ``solve_ivp`` with events on the tyre load."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from support.reference_model import GRAVITY, TABLE1, state_space

from qc_model.discretize import discretize
from qc_model.exact_step import ActuatorTyreOptions, ExactStep
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset

CAR = vehicle_preset('table1')
MODEL = quarter_car(CAR)
DT = 0.001


def test_with_every_option_off_the_step_is_the_plain_one_bit_for_bit():
    plain, step = discretize(MODEL, DT), ExactStep(MODEL, CAR, DT)
    rng = np.random.default_rng(1)
    x = np.zeros(4)
    for _ in range(200):
        u, zr0, zr1 = rng.normal(0, 500), rng.normal(0, 0.01), rng.normal(0, 0.01)
        result = step.step(x, 0.0, u, zr0, zr1)
        assert np.array_equal(result.state, plain.step(x, u, zr0, zr1))
        assert result.applied_force == u and result.time_airborne == 0.0
        x = result.state


def test_limit_and_lag_against_a_five_state_exponential():
    limit, tau = 300.0, 0.015
    step = ExactStep(MODEL, CAR, DT, ActuatorTyreOptions(limit, tau))
    A, B, E = state_space(**TABLE1)
    M = np.zeros((8, 8))  # [x, f, c, zr, s]
    M[:4, :4], M[:4, 4], M[:4, 6], M[:4, 7] = A, B[:, 0], E[:, 0], E[:, 1]
    M[4, 4], M[4, 5], M[6, 7] = -1 / tau, 1 / tau, 1.0
    F = expm(M * DT)
    rng = np.random.default_rng(2)
    x, f, reference = np.zeros(4), 0.0, np.zeros(5)
    for _ in range(500):
        u, zr0, zr1 = rng.normal(0, 600), rng.normal(0, 0.01), rng.normal(0, 0.01)
        result = step.step(x, f, u, zr0, zr1)
        c = min(max(u, -limit), limit)
        reference = F[:5] @ np.concatenate([reference, [c, zr0, (zr1 - zr0) / DT]])
        x, f = result.state, result.applied_force
        np.testing.assert_allclose(np.append(x, f), reference, rtol=1e-9, atol=1e-12)
        assert abs(f) <= limit


def tyre_load(t, y, zr0, s):
    return (TABLE1['m1'] + TABLE1['m2']) * GRAVITY + TABLE1['k2'] * (zr0 + s * t - y[2]) \
        + TABLE1['b2'] * (s - y[3])


def reference_step(y, u, zr0, zr1):
    """One step by solve_ivp; returns (state, [(start, end) of each flight inside the step])."""
    m1, m2, k1, b1 = TABLE1['m1'], TABLE1['m2'], TABLE1['k1'], TABLE1['b1']
    static = (m1 + m2) * GRAVITY
    s = (zr1 - zr0) / DT

    def rhs(t, y):
        tyre = max(0.0, tyre_load(t, y, zr0, s))
        return [y[1], (-k1 * (y[0] - y[2]) - b1 * (y[1] - y[3]) + u) / m1, y[3],
                (k1 * (y[0] - y[2]) + b1 * (y[1] - y[3]) + tyre - static - u) / m2]

    def event(t, y):
        return tyre_load(t, y, zr0, s)

    t, flights, in_air = 0.0, [], tyre_load(0.0, y, zr0, s) < 0.0
    while t < DT:
        sol = solve_ivp(rhs, (t, DT), y, method='DOP853', rtol=1e-13, atol=1e-15,
                        events=event, dense_output=True)
        crossings = [te for te in sol.t_events[0] if te > t + 1e-13]
        end = crossings[0] if crossings else DT
        if in_air:
            flights.append((t, end))
        y, t, in_air = sol.sol(end), end, not in_air
    return y, flights


def test_lift_off_against_solve_ivp_with_events():
    """A bump that throws the passive wheel: up 0.1 m in 5 ms, down again 0.2 s later."""
    step = ExactStep(MODEL, CAR, DT, ActuatorTyreOptions(tire_lift_off=True))
    time = np.arange(451) * DT
    road = np.interp(time, [0.1, 0.105, 0.3, 0.305], [0.0, 0.1, 0.1, 0.0])
    x = y = np.zeros(4)
    airborne, switches = 0.0, 0
    for k in range(len(time) - 1):
        result = step.step(x, 0.0, 0.0, road[k], road[k + 1])
        y, flights = reference_step(y, 0.0, road[k], road[k + 1])
        flown = sum(end - start for start, end in flights)
        # the switching instants to 1e-9 s: the time airborne in each step agrees that well
        assert result.time_airborne == pytest.approx(flown, abs=1e-9)
        switches += sum((start > 0.0) + (end < DT) for start, end in flights)
        scale = np.array([0.2, 2.0, 0.2, 5.0])
        np.testing.assert_allclose(result.state / scale, y / scale, rtol=0, atol=1e-9)
        x, airborne = result.state, airborne + flown
    assert airborne > 0.02 and switches >= 4  # several flights, each found inside a step


def test_bad_options_are_refused_naming_the_value():
    for bad in ({'force_limit': -1.0}, {'actuator_time_constant': float('nan')},
                {'force_limit': float('inf')}):
        with pytest.raises(ValueError, match=list(bad)[0]):
            ActuatorTyreOptions(**bad)
