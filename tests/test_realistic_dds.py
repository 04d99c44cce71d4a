"""The realistic plant over DDS: actuator limit and lag, wheel lift-off, sensors and their noise,
and the bad values the plant refuses, each checked against an integration written here.

The reference for the actuator is the 5-state model (car plus the lag's force) stepped by one
matrix exponential built here from ``support.reference_model``'s matrices; for lift-off it is
scipy's ``solve_ivp`` with events on the tyre load, at tight tolerances.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from support.episodes import LQR_K, POTHOLE, connect
from support.reference_model import GRAVITY, TABLE1, state_space
from support.streams import JointStateStream

from qc_client.sil_client import SilError
from qc_common.episode import Outcome

DT = 0.001


def wait_matched(streams):
    for stream in streams:
        stream.wait_matched()


def five_state_step(dt, tau):
    """The exact step of [z1, z1', z2, z2', f] with the clipped command c held and the road
    linear: returns step(x5, c, zr0, zr1)."""
    A, B, E = state_space(**TABLE1)
    # [x (4), f, c, zr, s]
    M = np.zeros((8, 8))
    M[:4, :4], M[:4, 4], M[:4, 6], M[:4, 7] = A, B[:, 0], E[:, 0], E[:, 1]
    M[4, 4], M[4, 5] = -1.0 / tau, 1.0 / tau
    M[6, 7] = 1.0
    F = expm(M * dt)

    def step(x5, c, zr0, zr1):
        return F[:5] @ np.concatenate([x5, [c, zr0, (zr1 - zr0) / dt]])
    return step


def test_force_limit_and_lag_match_the_five_state_model(start_set, ros_node):
    limit, tau = 800.0, 0.02
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 1.0, 'force_limit': limit,
                                   'actuator_time_constant': tau},
              controller={'gains': LQR_K})
    applied = JointStateStream(ros_node, 'actuator_applied')
    client = connect(ros_node)
    wait_matched([applied])
    result = client.run_episode('actuator')
    assert result.outcome is Outcome.DONE
    n = result.status.steps + 1
    applied.wait_for(n)

    road = result.positions[:, 2]
    step = five_state_step(DT, tau)
    x5, states, lag = np.zeros(5), [], []
    K = np.array(LQR_K)
    for k in range(n):
        states.append(x5[:4])
        lag.append(x5[4])
        if k + 1 < n:
            command = -float(K @ x5[:4])  # the controller's answer, computed here
            x5 = step(x5, min(max(command, -limit), limit), road[k], road[k + 1])
    states, lag = np.array(states), np.array(lag)
    received = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                                result.positions[:, 1], result.velocities[:, 1]])
    scale = np.abs(states).max(axis=0)
    np.testing.assert_allclose(received / scale, states / scale, rtol=0, atol=1e-9)
    # the limit was reached, so the test says something about clipping
    assert np.abs(-(states @ K)).max() > 2 * limit
    applied_force = applied.values('effort', result.time)[:, 0]
    np.testing.assert_allclose(applied_force / limit, lag / limit, rtol=0, atol=1e-9)
    assert np.abs(applied_force).max() <= limit * (1 + 1e-12)


def test_an_ideal_actuator_applies_the_command_just_before_each_state(start_set, ros_node):
    """Defaults: the applied force stamped t_k is the command of step k-1 (it acted up to t_k);
    the sensors read the exact accelerations and travel of the same step."""
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.5},
              controller={'gains': LQR_K})
    applied = JointStateStream(ros_node, 'actuator_applied')
    sensors = JointStateStream(ros_node, 'sensors')
    client = connect(ros_node)
    wait_matched([applied, sensors])
    result = client.run_episode('ideal')
    n = result.status.steps + 1
    applied.wait_for(n)
    sensors.wait_for(n)
    f = applied.values('effort', result.time)[:, 0]
    np.testing.assert_array_equal(f[1:], result.force[:-1])
    assert f[0] == 0.0
    A, B, E = state_space(**TABLE1)
    x = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                         result.positions[:, 1], result.velocities[:, 1]])
    road = result.positions[:, 2]
    rate_before = np.concatenate([[0.0], np.diff(road) / DT])  # the road's rate up to t_k
    derivative = x @ A.T + np.outer(f, B[:, 0]) + np.outer(road, E[:, 0]) \
        + np.outer(rate_before, E[:, 1])
    read = sensors.values('position', result.time)
    assert list(sensors.by_stamp[0].name) == ['body_acceleration', 'wheel_acceleration',
                                              'suspension_deflection']
    expected = np.column_stack([derivative[:, 1], derivative[:, 3], x[:, 0] - x[:, 2]])
    scale = np.abs(expected).max(axis=0)
    np.testing.assert_allclose(read / scale, expected / scale, rtol=0, atol=1e-9)


def reference_lift_off(road, forces, dt):
    """States and time airborne of the car with a tyre that cannot pull, by solve_ivp with
    events on the tyre load, step by step (force held, road linear)."""
    m1, m2, k1, k2, b1, b2 = (TABLE1[k] for k in ('m1', 'm2', 'k1', 'k2', 'b1', 'b2'))
    static = (m1 + m2) * GRAVITY

    def load(t, y, zr0, s):
        return static + k2 * (zr0 + s * t - y[2]) + b2 * (s - y[3])

    def rhs(t, y, zr0, s, u):
        z1, v1, z2, v2 = y
        tyre = max(0.0, load(t, y, zr0, s))
        return [v1, (-k1 * (z1 - z2) - b1 * (v1 - v2) + u) / m1, v2,
                (k1 * (z1 - z2) + b1 * (v1 - v2) + tyre - static - u) / m2]

    def event(t, y, zr0, s, u):
        return load(t, y, zr0, s)

    y, states, airborne = np.zeros(4), [np.zeros(4)], 0.0
    for k in range(len(road) - 1):
        s = (road[k + 1] - road[k]) / dt
        t, in_air = 0.0, load(0.0, y, road[k], s) < 0.0  # a phase per step start, then toggled
        while t < dt:
            sol = solve_ivp(rhs, (t, dt), y, args=(road[k], s, forces[k]), method='DOP853',
                            rtol=1e-12, atol=1e-13, events=event, dense_output=True)
            crossings = [te for te in sol.t_events[0] if te > t + 1e-12]
            end = crossings[0] if crossings else dt
            if in_air:
                airborne += end - t
            y, t, in_air = sol.sol(end), end, not in_air
        states.append(y)
    return np.array(states), airborne


def test_lift_off_matches_solve_ivp_and_the_tyre_never_pulls(start_set, ros_node):
    """A 0.1 m ledge met at 0.2 s throws the passive wheel off the road."""
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.8, 'tire_lift_off': True},
              controller={'gains': [0.0] * 4})
    sensors = JointStateStream(ros_node, 'sensors')
    applied = JointStateStream(ros_node, 'actuator_applied')
    client = connect(ros_node)
    wait_matched([sensors, applied])
    result = client.run_episode('lift_off')
    assert result.outcome is Outcome.DONE
    n = result.status.steps + 1
    sensors.wait_for(n)
    road = result.positions[:, 2]
    states, airborne = reference_lift_off(road, result.force, DT)
    assert airborne > 0.01
    assert result.status.time_airborne == pytest.approx(airborne, abs=1e-6)
    received = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                                result.positions[:, 1], result.velocities[:, 1]])
    scale = np.abs(states).max(axis=0)
    np.testing.assert_allclose(received / scale, states / scale, rtol=0, atol=1e-6)
    # the tyre load just before each sample, from the wheel's equation with the sensed
    # acceleration: never a pull
    m1, m2, k1, b1 = TABLE1['m1'], TABLE1['m2'], TABLE1['k1'], TABLE1['b1']
    wheel_acceleration = sensors.values('position', result.time)[:, 1]
    x = received
    tyre = (m2 * wheel_acceleration - k1 * (x[:, 0] - x[:, 2]) - b1 * (x[:, 1] - x[:, 3])
            + (m1 + m2) * GRAVITY)
    assert tyre.min() >= -1e-6 * (m1 + m2) * GRAVITY
    assert np.count_nonzero(np.abs(tyre) < 1e-6 * (m1 + m2) * GRAVITY) > 5  # it was airborne


def test_noise_is_seeded_biased_and_repeatable(start_set, ros_node):
    std, bias = [0.3, 0.2, 1e-3], [0.05, -0.1, 2e-3]
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.3, 'noise_std': std,
                                   'noise_bias': bias, 'noise_seed': 11},
              controller={'gains': LQR_K})
    sensors = JointStateStream(ros_node, 'sensors')
    client = connect(ros_node)
    wait_matched([sensors])
    reads = []
    for name in ('first', 'second'):
        sensors.by_stamp.clear()
        result = client.run_episode(name)
        sensors.wait_for(result.status.steps + 1)
        reads.append(sensors.values('position', result.time))
    np.testing.assert_array_equal(reads[0], reads[1])
    # against the true travel (the state's z1 - z2): the bias and spread asked for
    error = reads[1][:, 2] - (result.positions[:, 0] - result.positions[:, 1])
    assert error.mean() == pytest.approx(bias[2], abs=4 * std[2] / math.sqrt(len(error)))
    assert error.std() == pytest.approx(std[2], rel=0.15)
    client.set_parameters('plant', {'noise_seed': 12})
    sensors.by_stamp.clear()
    result = client.run_episode('third')
    sensors.wait_for(result.status.steps + 1)
    assert not np.array_equal(sensors.values('position', result.time), reads[0])


BAD_VALUES = [('force_limit', -1.0), ('actuator_time_constant', -0.01), ('force_limit', math.nan),
              ('noise_std', [0.1, 0.1]), ('noise_std', [0.1, -0.1, 0.0]),
              ('noise_bias', [0.0, math.nan, 0.0])]


def test_bad_realistic_values_are_refused_and_the_plant_runs_on(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.05},
              controller={'gains': LQR_K})
    client = connect(ros_node)
    for name, value in BAD_VALUES:
        with pytest.raises(SilError) as refused:
            client.set_parameters('plant', {name: value})
        reason = str(refused.value).split('}: ', 1)[1]  # the plant's own words
        assert name in reason and (repr(value) in reason or str(value) in reason), reason
        kept = client.get_parameters('plant', [name])[name]
        assert list(kept) == [0.0] * 3 if name.startswith('noise') else kept == 0.0
    assert client.run_episode('after').outcome is Outcome.DONE
