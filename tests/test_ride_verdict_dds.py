"""The ride tuning's verdict over DDS: a tuning like ``./run.sh --tune ride`` (the realistic car,
the fitted skyhook and comfort LQR, the offline search confirmed over DDS, validation roads) on
a worker set of real processes; its validation episodes read back from the worker plant's own
bag with ``rosbags`` (not the project's reader), their Wk RMS recomputed with the tests' own
actuator (clipping and lag) and Wk filter, against the figures and the verdict of the result;
and bad validation and baseline settings refused with exit code 2 and one line."""

import math
import re
import subprocess

import numpy as np
import pytest
from support.bags import bag_episodes, episode_arrays
from support.reference_model import TABLE1
from support.ride import body_acceleration, wk_rms

from qc_client.processes import ros_args
from qc_tuner.results import read_result

NAMESPACE = '/w0'
FORCE_LIMIT, TAU, TRAVEL_LIMIT = 2000.0, 0.01, 0.15
# TUNING['ride'] of qc_bringup.sil with its RIDE_CAR, without the Pareto sweep
RIDE = {'objective': 'ride', 'travel_limit': TRAVEL_LIMIT,
        'roads': ['pothole', 'bump', 'iso8608'], 'search_space': 'gains',
        'state_convention': 'deflection', 'seed_designs': ['skyhook', 'comfort_lqr', 'lqr'],
        'offline_first': True, 'pareto_points': 0, 'plant.force_limit': FORCE_LIMIT,
        'plant.actuator_time_constant': TAU, 'plant.tire_lift_off': True}
# small, but enough for the refinement to leave the best fitted seed (8 x 3 + 4 never does)
SMALL = {'population': 16, 'iterations': 2, 'refine_iterations': 20}
SEEDS = [9001, 9002, 9003, 9004]  # the default validation_seeds
LABELS = [*(f'iso8608_seed{s}' for s in SEEDS), 'pothole_x0.8', 'pothole_x1.2', 'bump_x0.8',
          'bump_x1.2']
DESIGNS = ('tuned', 'passive', 'lqr_absolute', 'lqr_deflection', 'skyhook', 'comfort_lqr')
BASELINES = DESIGNS[1:]
DT = 0.004  # the tuner's default sample time
# the default skyhook_bounds: 50 times the body's critical damping, but a gain margin of 2 below
# the sampled loop's edge c = 2 M1 / dt
SKYHOOK_BOUNDS = (100.0, min(100.0 * math.sqrt(TABLE1['k1'] * TABLE1['m1']), TABLE1['m1'] / DT))


def applied_force(command, dt, limit=FORCE_LIMIT, tau=TAU):
    """The tests' own actuator: the command clipped to +-limit and held over the step, lagged
    by tau: f_0 = 0, f_{k+1} = e^{-dt/tau} f_k + (1 - e^{-dt/tau}) c_k (f_k acts from t_k)."""
    decay = math.exp(-dt / tau)
    force = np.zeros(len(command))
    for k in range(len(command) - 1):
        clipped = min(max(float(command[k]), -limit), limit)
        force[k + 1] = decay * force[k] + (1.0 - decay) * clipped
    return force


def feedback(gains, convention, positions, velocities):
    """u = -K x of the recorded states, x in the design's state convention."""
    z1, z2, zr = positions.T
    v1, v2, _ = velocities.T
    x = (np.column_stack([z1, v1, z2, v2]) if convention == 'absolute'
         else np.column_stack([z1 - z2, v1, z2 - zr, v2]))
    return -(x @ np.asarray(gains, dtype=float))


def test_a_ride_tuning_over_dds_beats_the_fitted_baselines_on_roads_it_never_saw(
        start_set, start_node, tmp_path):
    start_set(NAMESPACE, plant={'autostart': False})
    output = tmp_path / 'ride.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': [NAMESPACE], 'output': str(output), **RIDE, **SMALL}))
    assert tuner.process.wait(480) == 0, tuner.log()[-4000:]
    result = read_result(str(output))
    validation, comparison = result['validation'], result['comparison']
    assert sorted(validation['roads']) == sorted(LABELS)
    assert validation['seeds'] == SEEDS
    assert validation['bag'] == str(tmp_path / 'ride_validation')
    assert sorted(validation['metrics']) == sorted(DESIGNS)
    designs = result['baseline_designs']
    assert sorted(designs) == sorted(BASELINES)
    gains = {name: d['gains'] for name, d in designs.items()}
    conventions = {name: d['state_convention'] for name, d in designs.items()}
    gains['tuned'], conventions['tuned'] = result['best_gains'], 'deflection'
    dt, steps = result['settings']['dt'], result['settings']['steps']

    # every validation episode, once, by its name in the plant's bag
    episodes = bag_episodes(validation['bag'], NAMESPACE)
    names = {}
    for name in episodes:
        match = re.fullmatch(r'validation_(.+)#(\d+)', name)
        assert match, name
        assert match.group(1) not in names, (name, names.get(match.group(1)))
        names[match.group(1)] = name
    expected = {f'{design}_{label}' for design in DESIGNS for label in LABELS}
    assert set(names) == expected, sorted(set(names) ^ expected)

    wk, travel = {}, {}
    for design in DESIGNS:
        for label in LABELS:
            name = names[f'{design}_{label}']
            time, positions, velocities, command, reported = episode_arrays(
                episodes[name], steps, round(dt * 1e9))
            # it is the design's episode: each command is -K x of the state it answers
            np.testing.assert_allclose(
                command, feedback(gains[design], conventions[design], positions, velocities),
                rtol=1e-9, atol=1e-9 * max(1.0, np.abs(command).max()), err_msg=name)
            force = applied_force(command, dt)
            # the plant applied what the tests' actuator model says
            np.testing.assert_allclose(reported, force, rtol=0, atol=1e-9 * FORCE_LIMIT,
                                       err_msg=name)
            wk[design, label] = wk_rms(time, body_acceleration(positions, velocities, force))
            travel[design, label] = float(np.abs(positions[:, 0] - positions[:, 1]).max())
    # the cost of each design on the validation roads: mean over them of Wk RMS / passive's
    cost = {design: float(np.mean([wk[design, label] / wk['passive', label]
                                   for label in LABELS])) for design in DESIGNS}

    failed = []

    def check(ok, text):
        if not ok:
            failed.append(text)

    # 1. the result's figures, from the bag
    metrics = validation['metrics']
    for design in DESIGNS:
        for label in LABELS:
            m = metrics[design][label]
            check(m['wk_rms'] == pytest.approx(wk[design, label], rel=1e-6),
                  f'{design} {label}: wk_rms {m["wk_rms"]!r}, from the bag {wk[design, label]!r}')
            check(m['travel_peak'] == pytest.approx(travel[design, label], rel=1e-9),
                  f'{design} {label}: travel_peak {m["travel_peak"]!r}, from the bag '
                  f'{travel[design, label]!r}')
        over = [label for label in LABELS if travel[design, label] > TRAVEL_LIMIT]
        check(('travel_limit' in comparison['broken_limits'][design]) == bool(over),
              f'{design}: broken_limits {comparison["broken_limits"][design]}, travel over '
              f'{TRAVEL_LIMIT} m on {over}')
    for design in ('tuned', 'skyhook'):
        for label in LABELS:
            ratio = metrics[design][label]['wk_rms'] / metrics['passive'][label]['wk_rms']
            mine = wk[design, label] / wk['passive', label]
            check(ratio == pytest.approx(mine, rel=1e-6),
                  f'{design} {label}: Wk RMS over passive {ratio!r}, from the bag {mine!r}')
        check(comparison['cost'][design] == pytest.approx(cost[design], rel=1e-6),
              f"{design}: comparison cost {comparison['cost'][design]!r}, from the bag (mean "
              f'Wk RMS over the passive episode\'s) {cost[design]!r}')

    # 2. the verdict: on the validation roads (from the bag), and on the training roads
    best = min(BASELINES, key=lambda name: cost[name])
    check(comparison['on'] == 'validation' and comparison['best_baseline'] == best,
          f"on {comparison['on']!r}, best_baseline {comparison['best_baseline']!r}; from the "
          f'bag {best!r} (costs {cost})')
    check(cost['tuned'] < cost['passive'],
          f"validation: tuned {cost['tuned']!r} not below passive {cost['passive']!r}")
    check(cost['tuned'] <= 1.02 * cost[best],
          f"validation: tuned {cost['tuned']!r} above 1.02 x {best} {cost[best]!r}")
    check(comparison['vs_best_baseline_percent'] <= 2.0,
          f"vs_best_baseline_percent {comparison['vs_best_baseline_percent']!r}")
    check(comparison['vs_passive_percent'] < 0.0,
          f"vs_passive_percent {comparison['vs_passive_percent']!r}")
    training = comparison['training']
    check(training['on'] == 'training', f"training on {training['on']!r}")
    for name in BASELINES:
        check(training['cost']['tuned'] < training['cost'][name],
              f"training: tuned {training['cost']['tuned']!r} not below {name} "
              f"{training['cost'][name]!r}")
    largest = result['confirmed']['largest_relative_difference']
    check(largest < 1e-9,
          f'offline-first confirmation: largest relative difference {largest!r}')
    skyhook = designs['skyhook']
    damping = skyhook['gains'][1]
    check(skyhook['gains'] == [0.0, damping, 0.0, 0.0] and skyhook['parameters'] == {
        'damping': damping} and skyhook['state_convention'] == 'deflection',
          f'skyhook {skyhook}')
    check(SKYHOOK_BOUNDS[0] <= damping <= SKYHOOK_BOUNDS[1],
          f'skyhook damping {damping!r} outside {SKYHOOK_BOUNDS}')
    assert not failed, '\n'.join(failed)


def refusal(ros_env, tmp_path, parameters):
    """The one stderr line of the offline tuner refusing ``parameters`` with exit code 2."""
    out = tmp_path / 'never.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'output': str(out), **parameters})],
        env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in proc.stderr, proc.stderr
    assert not out.exists() and not (tmp_path / 'never.yaml.checkpoint.json').exists()
    return lines[0]


@pytest.mark.parametrize('parameters, named', [
    ({'road.seed': 5, 'validation_seeds': [5, 6]}, ['validation_seeds', r'\b5\b']),
    ({'objective': 'ride', 'seed_designs': ['nope']}, ['seed_designs', "'nope'"]),
    ({'objective': 'ride', 'skyhook_bounds': [0.0, 1000.0]}, ['skyhook_bounds', r'\b0\.0\b']),
    ({'objective': 'ride', 'skyhook_bounds': [1000.0, 1000.0]},
     ['skyhook_bounds', r'1000\.0\D+1000\.0']),
    ({'objective': 'ride', 'skyhook_bounds': [2000.0, 1000.0]},
     ['skyhook_bounds', r'2000\.0\D+1000\.0']),
], ids=['validation-seed-is-the-road-seed', 'unknown-seed-design', 'skyhook-lower-0',
        'skyhook-lower-equals-upper', 'skyhook-lower-above-upper'])
def test_bad_validation_and_baseline_settings_exit_2_in_one_line_naming_the_value(
        ros_env, tmp_path, parameters, named):
    line = refusal(ros_env, tmp_path, parameters)
    for pattern in named:
        assert re.search(pattern, line), (pattern, line)
