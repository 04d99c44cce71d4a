"""The semi-active damper's switching laws over DDS: qc_controller's ``add`` and ``sh_add`` on a
semi-active plant, against the tests' own integration of the plant's rule under the laws as the
literature writes them (Savaresi et al.), fed the body acceleration just before each state; and
a bad crossover refused."""

import math

import numpy as np
import pytest
from support.episodes import POTHOLE, connect
from support.semi_active import RANGE, integrate

from qc_client.sil_client import SilError
from qc_common.episode import Outcome

DT, TAU, CROSSOVER = 0.001, 0.01, 2.0


def add(low, high):
    def law(x, acceleration):
        v = x[1] - x[3]
        return -(high if acceleration * v > 0 else low) * v
    return law


def sh_add(low, high, crossover):
    alpha = 1.0 / (2.0 * math.pi * crossover)

    def law(x, acceleration):
        v = x[1] - x[3]
        if x[1] ** 2 - alpha ** 2 * acceleration ** 2 > 0:
            hard = x[1] * v > 0
        else:
            hard = acceleration * v > 0
        return -(high if hard else low) * v
    return law


@pytest.mark.parametrize('name', ['add', 'sh_add'])
def test_switching_laws_ride_as_the_tests_own_integration(start_set, ros_node, name):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.8,
                                   'actuator': 'semi_active', 'damping_range': list(RANGE),
                                   'actuator_time_constant': TAU, 'tire_lift_off': True},
              controller={'law': name, 'sh_add_crossover': CROSSOVER})
    client = connect(ros_node)
    result = client.run_episode(name)
    assert result.outcome is Outcome.DONE
    law = add(*RANGE) if name == 'add' else sh_add(*RANGE, CROSSOVER)
    road = result.positions[:, 2]
    states, coefficients, _ = integrate(road, law, DT, TAU, True)
    received = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                                result.positions[:, 1], result.velocities[:, 1]])
    scale = np.abs(states).max(axis=0)
    np.testing.assert_allclose(received / scale, states / scale, rtol=0, atol=1e-7)
    # the laws asked for both ends of the range
    v = received[:-1, 1] - received[:-1, 3]
    asked = -result.force[:-1] / np.where(v != 0, v, 1.0)
    moving = np.abs(v) > 1e-6
    assert np.isclose(asked[moving], RANGE[0]).any() and np.isclose(asked[moving], RANGE[1]).any()


def test_a_bad_crossover_is_refused_and_the_law_kept(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.1},
              controller={'law': 'sh_add'})
    client = connect(ros_node)
    for value in (0.0, -1.0, math.inf):
        with pytest.raises(SilError) as refused:
            client.set_parameters('controller', {'sh_add_crossover': value})
        assert 'sh_add_crossover' in str(refused.value)
    assert client.get_parameters('controller', ['sh_add_crossover'])['sh_add_crossover'] == 2.0
    assert client.run_episode('after').outcome is Outcome.DONE
