"""A semi-active tuning over DDS, like ``./run.sh --tune semi_active`` but small, on a worker
set of real processes: the car it records, the semi-active baselines it fits, the plain car as
passive, its validation episodes read back from the worker plant's bag with ``rosbags`` and
checked against the tests' own damper rule and Wk filter, the which-suspension table, and a bad
damper refused by the tuner in one line."""

import re
import subprocess

import numpy as np
import pytest
from support.bags import bag_episodes, episode_arrays
from support.reference_model import TABLE1
from support.ride import body_acceleration, wk_rms
from support.semi_active import RANGE, coefficients

from qc_analysis.tuning_report import tuning_section
from qc_client.processes import ros_args
from qc_tuner.results import read_result

NAMESPACE = '/w0'
TAU, TRAVEL_LIMIT = 0.01, 0.15
SEMI = {'objective': 'ride', 'travel_limit': TRAVEL_LIMIT,
        'roads': ['pothole', 'bump', 'iso8608'], 'search_space': 'gains',
        'state_convention': 'deflection', 'sampler': 'cmaes',
        'seed_designs': ['skyhook_passive', 'hybrid', 'comfort_lqr', 'fixed_damping'],
        'lower_bounds': [-20000.0, -10000.0, -40000.0, -10000.0],
        'upper_bounds': [20000.0, 10000.0, 40000.0, 10000.0], 'offline_first': True,
        'population': 8, 'iterations': 3, 'plant.actuator': 'semi_active',
        'plant.damping_range': list(RANGE), 'plant.actuator_time_constant': TAU,
        'plant.tire_lift_off': True}
SEMI_BASELINES = {'fixed_damping', 'groundhook', 'hybrid', 'skyhook_passive'}
CHECKED = ('tuned', 'fixed_damping', 'skyhook_passive')


def deflection_feedback(gains, positions, velocities):
    z1, z2, zr = positions.T
    x = np.column_stack([z1 - z2, velocities[:, 0], z2 - zr, velocities[:, 1]])
    return -(x @ np.asarray(gains, dtype=float))


def test_a_semi_active_tuning_over_dds_rides_better_than_passive_and_says_which_suspension(
        start_set, start_node, tmp_path):
    start_set(NAMESPACE, plant={'autostart': False})
    output = tmp_path / 'semi.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': [NAMESPACE], 'output': str(output), **SEMI}))
    assert tuner.process.wait(600) == 0, tuner.log()[-4000:]
    result = read_result(str(output))
    plant = result['settings']['plant']
    assert plant['actuator'] == 'semi_active' and plant['damping_range'] == list(RANGE)
    designs = result['baseline_designs']
    assert SEMI_BASELINES <= set(designs) and {'skyhook', 'comfort_lqr'} <= set(designs)
    low, high = RANGE
    damping = designs['fixed_damping']['parameters']['damping']
    assert low <= damping <= high
    assert designs['fixed_damping']['gains'] == [0.0, damping, 0.0, -damping]
    training, comparison = result['comparison']['training'], result['comparison']
    # passive is the plain car the objective normalises by
    assert training['cost']['passive'] == pytest.approx(1.0, rel=1e-9)
    assert training['cost']['tuned'] <= min(training['cost'][name] for name in SEMI_BASELINES)
    assert comparison['on'] == 'validation' and comparison['vs_passive_percent'] < -10.0

    # the validation episodes as the worker's plant recorded them
    validation = result['validation']
    dt, steps = result['settings']['dt'], result['settings']['steps']
    episodes = bag_episodes(validation['bag'], NAMESPACE)
    names = {re.fullmatch(r'validation_(.+)#\d+', name).group(1): name for name in episodes}
    gains = {name: designs[name]['gains'] for name in CHECKED if name != 'tuned'}
    gains['tuned'] = result['best_gains']
    b1 = TABLE1['b1']
    for design in CHECKED:
        for label in validation['roads']:
            name = names[f'{design}_{label}']
            time, positions, velocities, command, reported = episode_arrays(
                episodes[name], steps, round(dt * 1e9))
            np.testing.assert_allclose(command, deflection_feedback(
                gains[design], positions, velocities), rtol=1e-9,
                atol=1e-9 * max(1.0, np.abs(command).max()), err_msg=name)
            v = velocities[:, 0] - velocities[:, 1]
            c = coefficients(command, v, dt, TAU)
            assert np.all((c >= low) & (c <= high))
            # the plant's damper force: -c_k v_k of each step, reported with the state after it
            np.testing.assert_allclose(reported[1:], -c[:-1] * v[:-1], rtol=0,
                                       atol=1e-9 * high, err_msg=name)
            wk = wk_rms(time, body_acceleration(positions, velocities, -(c - b1) * v))
            assert validation['metrics'][design][label]['wk_rms'] == pytest.approx(wk, rel=1e-6)
            energy = float(np.sum(c[:-1] * v[:-1] ** 2) * dt)
            assert validation['metrics'][design][label]['actuator_energy'] == pytest.approx(
                energy, rel=1e-9)

    study = result['suspensions']
    rows = {row['suspension']: row for row in study['rows']}
    assert list(rows) == ['passive', 'best fixed damping', 'semi-active', 'active',
                          'active, 0.2 s look-ahead']
    assert rows['passive']['wk_rms_ratio'] == pytest.approx(1.0, rel=1e-9)
    assert rows['passive']['energy'] is None
    assert rows['best fixed damping']['design'] == 'fixed_damping'
    assert rows['semi-active']['design'] in {'tuned', 'skyhook', 'comfort_lqr', *SEMI_BASELINES}
    assert rows['semi-active']['wk_rms_ratio'] < rows['best fixed damping']['wk_rms_ratio']
    assert rows['active, 0.2 s look-ahead']['design'] == 'preview_lq'
    section = tuning_section(result)
    assert '### Which suspension?' in section and '| semi-active |' in section
    assert 'a semi-active damper of [300, 4000] N s/m in place of b1' in section


@pytest.mark.parametrize('parameters, says', [
    ({'plant.actuator': 'semi_active', 'plant.damping_range': [500.0, 200.0]},
     'damping_range = [500.0, 200.0]'),
    ({'plant.actuator': 'semi_active', 'plant.damping_range': [0.0, 200.0]},
     '0 < c_min <= c_max'),
    ({'plant.actuator': 'valve'}, "plant.actuator = 'valve'"),
])
def test_the_tuner_refuses_a_bad_damper_in_one_line(ros_env, tmp_path, parameters, says):
    out = tmp_path / 'never.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'output': str(out), **parameters})],
        env=ros_env, capture_output=True, text=True, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and 'Traceback' not in proc.stderr, \
        proc.stderr
    assert says in lines[0], lines[0]
    assert not out.exists()
