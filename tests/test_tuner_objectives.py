"""The tuner's objectives: metrics against the tests' own model and Wk filter, the limits'
penalty, bad settings refused, and a ride tuning over DDS on an ISO 8608 road whose best episode,
read back from its bag, rides better than passive within the travel limit."""

from dataclasses import replace
import subprocess

import numpy as np
import pytest
from support.bags import read_bag
from support.reference_model import TABLE1, closed_loop_trajectory
from support.ride import body_acceleration, wk_rms

from qc_client.processes import ros_args
from qc_road.profiles import RoadProfile
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import PENALTY_BASE, Objective, episode_metrics
from qc_tuner.offline import offline_costs, offline_metrics
from qc_tuner.results import read_result

K_LQR = [291.6164657905, 2918.832201005, -21633.33028233, -1884.789136115]
STATIC_LOAD = (TABLE1['m1'] + TABLE1['m2']) * 9.80665


def independent_metrics(spec, gains, convention='absolute'):
    """ITSE, Wk RMS, peak travel, RMS and peak dynamic tyre load ratios and peak force of
    ``spec``'s episode, from the tests' own model, exact step and Wk filter."""
    time = np.arange(spec.steps + 1) * spec.dt
    road, road_rate = spec.road.sample(time)
    states, forces = closed_loop_trajectory(road, gains, convention, spec.dt)
    z1, z1_rate, z2, z2_rate = states.T
    positions = np.column_stack([z1, z2, road])
    velocities = np.column_stack([z1_rate, z2_rate, road_rate])
    weighted = time * (z1 - road) ** 2
    tyre = -(TABLE1['k2'] * (z2 - road) + TABLE1['b2'] * (z2_rate - road_rate)) / STATIC_LOAD
    return {'itse': float(np.sum(np.diff(time) * (weighted[1:] + weighted[:-1])) / 2),
            'wk_rms': wk_rms(time, body_acceleration(positions, velocities, forces)),
            'travel_peak': float(np.abs(z1 - z2).max()),
            'tyre_load_rms_ratio': float(np.sqrt(np.mean(tyre ** 2))),
            'tyre_load_peak_ratio': float(np.abs(tyre).max()),
            'force_peak': float(np.abs(forces).max())}, (time, positions, velocities, forces)


@pytest.mark.parametrize('profile', ['bump', 'iso8608'])
def test_episode_metrics_equal_an_independent_computation(profile):
    spec = EpisodeSpec(road=RoadProfile(profile))
    expected, (time, positions, velocities, forces) = independent_metrics(spec, K_LQR)
    got = episode_metrics(spec.vehicle, 'z1-zr', time, positions, velocities, forces)
    for name, value in expected.items():
        assert got[name] == pytest.approx(value, rel=1e-6), name
    # the offline backend gives the same from its own simulation
    offline = offline_metrics(spec, [K_LQR])
    for name, value in got.items():
        assert offline[name][0] == pytest.approx(value, rel=1e-9), name


def test_limits_cost_more_than_any_feasible_candidate_and_are_graded():
    objective = Objective('itse', travel_limit=0.05, force_limit=1000.0, no_lift_off=True)
    feasible = {'itse': 1e9, 'travel_peak': 0.05, 'force_peak': 1000.0, 'lift_off_ratio': 1.0}
    slightly = dict(feasible, force_peak=1001.0)
    far = dict(feasible, force_peak=2000.0, travel_peak=0.1)
    costs = [objective.cost(m) for m in (feasible, slightly, far)]
    assert costs[0] == 1e9 < PENALTY_BASE < costs[1] < costs[2]
    assert costs[2] == pytest.approx(PENALTY_BASE * (1 + 1.0 + 1.0))
    assert objective.cost(dict(feasible, lift_off_ratio=1.5)) == pytest.approx(
        PENALTY_BASE * 1.5)
    assert objective.cost(dict(feasible, itse=np.nan)) == np.inf


def test_the_ride_objective_is_1_for_the_passive_car_and_normalised_per_road():
    spec = EpisodeSpec(road=RoadProfile('iso8608'))
    passive = {k: float(v[0]) for k, v in offline_metrics(spec, [[0.0] * 4]).items()}
    ride = Objective('ride', road_holding_weight=0.5)
    costs = offline_costs(spec, ride, [[0.0] * 4, K_LQR], passive)
    assert costs[0] == pytest.approx(1.5, rel=1e-9)
    lqr, _ = independent_metrics(spec, K_LQR)
    plain, _ = independent_metrics(spec, [0.0] * 4)
    assert costs[1] == pytest.approx(lqr['wk_rms'] / plain['wk_rms'] + 0.5 * (
        lqr['tyre_load_rms_ratio'] / plain['tyre_load_rms_ratio']), rel=1e-6)


@pytest.mark.parametrize('parameters, message', [
    ({'objective': 'comfort'}, "objective"),
    ({'roads': ['pothole', 'cobbles']}, "'cobbles'"),
    ({'travel_limit': -0.1}, 'travel_limit'),
    ({'force_limit': float('nan')}, 'force_limit'),
    ({'road_holding_weight': 1.0}, "needs objective 'ride'"),
    ({'seed_designs': ['magic']}, "'magic'"),
    ({'seed_designs': ['passive'], 'search_space': 'lqr_weights'}, 'passive'),
])
def test_bad_objective_settings_exit_2_naming_the_value(ros_env, tmp_path, parameters, message):
    out = tmp_path / 'never.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner',
                           *ros_args('', {'backend': 'offline', 'output': str(out),
                                          **parameters})],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr and 'Traceback' not in proc.stderr, proc.stderr
    assert not out.exists()


def test_a_limit_no_candidate_meets_is_named_not_a_best_that_breaks_it(ros_env, tmp_path):
    out = tmp_path / 'tune.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'output': str(out), 'population': 6, 'iterations': 2,
        'force_limit': 10.0})], env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'no candidate met the limits force_limit 10 N' in proc.stderr, proc.stderr
    assert 'comparison' not in read_result(str(out)), 'no "best" that breaks the limit'


def test_a_limit_broken_on_one_road_of_several_is_no_feasible_best(ros_env, tmp_path):
    # on the absolute state (seeded with skyhook only: the comfort LQR, which keeps 5 cm, needs
    # the deflection state) the pot-hole takes every candidate past 5 cm of travel; the flat
    # road none: the mean cost is then a third of the penalty, and still no best within the
    # limits
    out = tmp_path / 'tune.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'output': str(out), 'population': 6, 'iterations': 2,
        'objective': 'ride', 'travel_limit': 0.05, 'roads': ['pothole', 'flat', 'bump'],
        'state_convention': 'absolute',
        'validation_seeds': [9001]})], env=ros_env, capture_output=True, text=True,
        timeout=120)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert 'no candidate met the limits travel_limit 0.05 m' in proc.stderr, proc.stderr
    assert 'comparison' not in read_result(str(out))


def test_a_ride_tuning_over_dds_rides_better_than_passive_within_the_travel_limit(
        start_set, start_node, tmp_path):
    start_set('/w0', plant={'autostart': False})
    output = tmp_path / 'ride.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': ['/w0'], 'output': str(output), 'population': 6, 'iterations': 3,
        'objective': 'ride', 'travel_limit': 0.1, 'road.profile': 'iso8608',
        'road.iso_class': 'C', 'road.speed': 20.0, 'search_space': 'lqr_weights',
        'state_convention': 'deflection', 'seed_designs': ['lqr']}))
    assert tuner.process.wait(240) == 0, tuner.log()[-3000:]
    result = read_result(str(output))
    assert result['objective'] == 'ride' and result['settings']['travel_limit'] == 0.1
    spec = replace(EpisodeSpec(road=RoadProfile('iso8608')), state_convention='deflection')
    # every scored episode's cost over DDS equals the offline backend's
    passive = {k: float(v[0]) for k, v in offline_metrics(spec, [[0.0] * 4]).items()}
    episodes = result['episodes']
    np.testing.assert_allclose([e['cost'] for e in episodes], offline_costs(
        spec, Objective('ride', travel_limit=0.1), [e['gains'] for e in episodes], passive),
        rtol=1e-9)
    # the best episode, from its bag, with the tests' own Wk filter
    messages = read_bag(result['best_episode']['bag'])
    states, forces = messages['/w0/state'], messages['/w0/actuator_force']
    assert len(states) == spec.steps + 1 and len(forces) == spec.steps + 1
    time = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states])
    positions = np.array([m.position for m in states])
    velocities = np.array([m.velocity for m in states])
    force = np.array([m.effort[0] for m in forces])
    tuned_wk = wk_rms(time, body_acceleration(positions, velocities, force))
    passive_wk = independent_metrics(spec, [0.0] * 4)[0]['wk_rms']
    assert tuned_wk < passive_wk, (tuned_wk, passive_wk)
    assert np.abs(positions[:, 0] - positions[:, 1]).max() <= 0.1
    assert result['best_metrics']['iso8608']['wk_rms'] == pytest.approx(tuned_wk, rel=1e-6)
    assert result['comparison']['vs_passive_percent'] < 0
    assert result['baselines']['passive']['iso8608']['wk_rms'] == pytest.approx(passive_wk,
                                                                                rel=1e-6)
