"""The ride verdict on the ideal car (no force limit, lag or lift-off): ``--tune ride``'s tuning
with ``plant.force_limit`` 0 beats every fitted baseline on its own roads and is no worse than
1.02 times the best on roads it never saw, and the validation figures of the tuned gains and
the fitted skyhook equal the tests' own model and Wk filter. The offline backend runs it (the
same costs to 1e-9 as over DDS, which tests/test_ride_verdict_dds.py holds on the realistic
car)."""

from dataclasses import replace
import subprocess

import numpy as np
import pytest
from support.reference_model import closed_loop_trajectory
from support.ride import body_acceleration, wk_rms

from qc_client.processes import ros_args
from qc_road.profiles import RoadProfile
from qc_tuner.results import read_result

IDEAL_RIDE = {'objective': 'ride', 'travel_limit': 0.15,
              'roads': ['pothole', 'bump', 'iso8608'], 'search_space': 'gains',
              'state_convention': 'deflection', 'seed_designs': ['skyhook', 'comfort_lqr', 'lqr'],
              'population': 16, 'iterations': 4, 'refine_iterations': 45}
DT, DURATION = 0.004, 3.0


def own_wk_rms(road: RoadProfile, gains) -> float:
    """Wk RMS of ``gains`` on the deflection state over ``road``, by the tests' own model,
    exact step and Wk filter."""
    time = np.arange(round(DURATION / DT) + 1) * DT
    height, rate = road.sample(time)
    states, forces = closed_loop_trajectory(height, gains, 'deflection', DT)
    positions = np.column_stack([states[:, 0], states[:, 2], height])
    velocities = np.column_stack([states[:, 1], states[:, 3], rate])
    return wk_rms(time, body_acceleration(positions, velocities, forces))


def test_on_the_ideal_car_the_tuned_gains_beat_the_fitted_baselines(ros_env, tmp_path):
    out = tmp_path / 'ideal.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        **IDEAL_RIDE, 'backend': 'offline', 'output': str(out)})],
        env=ros_env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = read_result(str(out))
    assert not any(result['settings']['plant'][k] for k in
                   ('force_limit', 'actuator_time_constant', 'tire_lift_off'))
    comparison, training = result['comparison'], result['comparison']['training']
    baselines = [name for name in comparison['cost'] if name != 'tuned']
    assert {'skyhook', 'comfort_lqr'} <= set(baselines)
    for name in baselines:
        assert training['cost']['tuned'] < training['cost'][name], (name, training['cost'])
    best = comparison['best_baseline']
    assert comparison['on'] == 'validation'
    assert comparison['cost']['tuned'] < comparison['cost']['passive']
    assert comparison['cost']['tuned'] <= 1.02 * comparison['cost'][best], comparison['cost']
    # the validation figures of the tuned gains and the fitted skyhook, independently
    tuning_road = RoadProfile(**result['settings']['road'])
    designs = {'tuned': result['best_gains'],
               'skyhook': result['baseline_designs']['skyhook']['gains']}
    for label, road in result['validation']['roads'].items():
        road = replace(tuning_road, profile=road['profile'], amplitude=road['amplitude'],
                       seed=road['seed'])
        passive = own_wk_rms(road, [0.0] * 4)
        for name, gains in designs.items():
            reported = result['validation']['metrics'][name][label]['wk_rms']
            assert reported == pytest.approx(own_wk_rms(road, gains), rel=1e-6), (name, label)
        assert result['validation']['metrics']['passive'][label]['wk_rms'] == \
            pytest.approx(passive, rel=1e-6)
