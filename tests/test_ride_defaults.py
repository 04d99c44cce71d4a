"""Issue 33 #1: a ride tuning of gains with the tuner's own defaults is as good as its own
fitted baselines: seeded with them, on the state that holds them, never reporting a best
worse than a design it measured, and saying so plainly when the search found nothing better.
The issue's command, on the offline backend (the same to 1e-9 as over DDS)."""

import subprocess

from qc_client.processes import ros_args
from qc_tuner.results import read_result

ISSUE = {'objective': 'ride', 'travel_limit': 0.1, 'road.profile': 'iso8608',
         'road.iso_class': 'C', 'road.speed': 20.0, 'road.seed': 7, 'dt': 0.002,
         'duration': 5.0, 'population': 8, 'iterations': 4, 'seed': 6, 'backend': 'offline'}


def tune(env, output, **parameters):
    return subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        **ISSUE, 'output': str(output), **parameters})], env=env, capture_output=True,
        text=True, timeout=300)


def test_the_issues_ride_tuning_is_feasible_and_beats_its_fitted_baselines(ros_env, tmp_path):
    proc = tune(ros_env, tmp_path / 'ride.yaml')
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = read_result(str(tmp_path / 'ride.yaml'))
    settings = result['settings']
    assert settings['state_convention'] == 'deflection'
    assert settings['seed_designs'] == ['skyhook', 'comfort_lqr']
    costs = result['comparison']['training']['cost']
    assert result['best_metrics']['iso8608']['travel_peak'] <= 0.1
    for name in ('skyhook', 'comfort_lqr'):
        assert costs['tuned'] <= costs[name] * (1 + 1e-9), costs


def test_a_users_state_convention_and_seeds_are_kept(ros_env, tmp_path):
    proc = tune(ros_env, tmp_path / 'abs.yaml', state_convention='absolute')
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = read_result(str(tmp_path / 'abs.yaml'))
    # the comfort LQR feeds back the tyre deflection, which the absolute state lacks
    assert result['settings']['state_convention'] == 'absolute'
    assert result['settings']['seed_designs'] == ['skyhook']
    # on that state no candidate of this seeded search beats the fitted skyhook it started from
    assert result['best_gains'] == result['baseline_designs']['skyhook']['gains']
    assert 'the search found nothing better than skyhook: the result is that design' \
        in proc.stderr, proc.stderr[-3000:]
    # and it loses to the comfort LQR on the deflection state: the verdict says so first
    comparison = result['comparison']
    assert comparison['best_baseline'] == 'comfort_lqr'
    assert 'the tuned gains LOSE to comfort_lqr' in proc.stderr, proc.stderr[-3000:]


def test_an_itse_tuning_keeps_the_papers_unseeded_absolute_search(ros_env, tmp_path):
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'population': 4, 'iterations': 2, 'duration': 0.5,
        'output': str(tmp_path / 'itse.yaml')})], env=ros_env, capture_output=True, text=True,
        timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    settings = read_result(str(tmp_path / 'itse.yaml'))['settings']
    assert settings['state_convention'] == 'absolute' and settings['seed_designs'] == []
