"""The semi-active damper over DDS: the plant's steps against the tests' own integration of
the contract's rule (``support.semi_active``: scipy's solve_ivp at tight tolerances, with events
on the tyre load), the force it reports, the car it announces, and the values it refuses, at
start and while running.
"""

import json
import subprocess

import numpy as np
import pytest
from std_msgs.msg import String
from support.episodes import LQR_K, POTHOLE, connect
from support.refusals import assert_one_line_refusal
from support.semi_active import RANGE, integrate
from support.streams import JointStateStream

from qc_client.sil_client import SilError
from qc_common.episode import Outcome
from qc_common.qos import EPISODE_QOS

DT = 0.001
TAU = 0.01
# skyhook on the body with a passive part: it asks for more than the damper gives and for
# forces of the wrong sign, so both ends of the range and the valve's lag are used
GAINS = [0.0, 3500.0, 0.0, -800.0]


def received_states(result):
    return np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                            result.positions[:, 1], result.velocities[:, 1]])


@pytest.mark.parametrize('lift_off', [False, True])
def test_semi_active_plant_matches_the_rule_integrated_here(start_set, ros_node, lift_off):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.8,
                                   'actuator': 'semi_active', 'damping_range': list(RANGE),
                                   'actuator_time_constant': TAU, 'tire_lift_off': lift_off},
              controller={'gains': GAINS})
    applied = JointStateStream(ros_node, 'actuator_applied')
    client = connect(ros_node)
    applied.wait_matched()
    result = client.run_episode('semi')
    assert result.outcome is Outcome.DONE
    n = result.status.steps + 1
    applied.wait_for(n)
    road = result.positions[:, 2]
    states, coefficients, forces = integrate(road, np.array(GAINS), DT, TAU, lift_off)
    received = received_states(result)
    scale = np.abs(states).max(axis=0)
    np.testing.assert_allclose(received / scale, states / scale, rtol=0, atol=1e-7)
    # the damper force of each step at its start, reported with the state the step reached
    effort = applied.values('effort', result.time)[:, 0]
    assert effort[0] == 0.0
    np.testing.assert_allclose(effort[1:] / np.abs(forces).max(), forces / np.abs(forces).max(),
                               rtol=0, atol=1e-7)
    # the range was used at both ends, and never left; the damper only takes energy out
    assert coefficients.min() < RANGE[0] * 1.05 and coefficients.max() > RANGE[1] * 0.9
    velocity = received[:-1, 1] - received[:-1, 3]
    assert np.all(effort[1:] * velocity <= 1e-9)
    if lift_off:
        assert result.status.time_airborne > 0.0


def test_semi_active_differs_from_the_force_actuator_on_the_same_gains(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.8},
              controller={'gains': GAINS})
    client = connect(ros_node)
    active = received_states(client.run_episode('active'))
    client.set_parameters('plant', {'actuator': 'semi_active'})
    semi = received_states(client.run_episode('semi'))
    assert np.abs(semi - active).max(axis=0)[0] > 0.1 * np.abs(active[:, 0]).max()


BAD = [('damping_range', [0.0, 4000.0], 'c_min <= c_max'),
       ('damping_range', [-5.0, 4000.0], '0 < c_min'),
       ('damping_range', [500.0, 300.0], 'c_min <= c_max'),
       ('damping_range', [300.0], 'two finite numbers'),
       ('damping_range', [300.0, 400.0, 500.0], 'two finite numbers'),
       ('damping_range', [300.0, float('inf')], 'two finite numbers'),
       ('actuator', 'magnetic', "allowed: 'active', 'semi_active'")]


def test_bad_damper_values_are_refused_and_a_change_applies_next_episode(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.2},
              controller={'gains': LQR_K})
    node, _ = ros_node
    cars = {}
    node.create_subscription(String, 'episode_status', lambda m: cars.update(
        {json.loads(m.data)['episode']: json.loads(m.data).get('car')}
        if json.loads(m.data)['event'] == 'started' else {}), EPISODE_QOS)
    client = connect(ros_node)
    for name, value, says in BAD:
        with pytest.raises(SilError) as refused:
            client.set_parameters('plant', {name: value})
        reason = str(refused.value).split('}: ', 1)[1]
        assert name in reason and says in reason, reason
        assert client.get_parameters('plant', ['actuator'])['actuator'] == 'active'
        assert list(client.get_parameters('plant', ['damping_range'])['damping_range']) == \
            list(RANGE)
    assert client.run_episode('active').outcome is Outcome.DONE
    assert cars['active']['actuator'] == 'active'
    client.set_parameters('plant', {'actuator': 'semi_active', 'damping_range': [400.0, 3000.0]})
    assert client.run_episode('semi').outcome is Outcome.DONE
    assert cars['semi']['actuator'] == 'semi_active'
    assert cars['semi']['damping_range'] == [400.0, 3000.0]


@pytest.mark.parametrize('override, says', [
    ('damping_range:=[0.0,100.0]', 'damping_range = [0.0, 100.0]'),
    ('damping_range:=[900.0,300.0]', 'damping_range = [900.0, 300.0]'),
    ('damping_range:=[300.0]', 'damping_range = [300.0]'),
    ('actuator:=hydraulic', "actuator = 'hydraulic'"),
])
def test_the_plant_refuses_a_bad_damper_at_start_in_one_line(ros_env, override, says):
    proc = subprocess.run(['ros2', 'run', 'qc_plant', 'plant', '--ros-args', '-p', override],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert_one_line_refusal(proc, says)
