"""``search_space: ride_weights``: the tuner tunes qc_controller's law preview_lq on a car that
shows the road ahead (``plant.lookahead_time``). Over DDS every candidate's cost equals the
offline backend's for the same weights (the plant's numerics, the law on the road ahead), the
result names the weights as ``best_parameters``, the law baselines join the others, the headline
says how the tuned law does against the best design without look-ahead and reports the MPC of
the same weights beside it, and the worker's controller is left on the tuned law; offline the
same run gives the same costs; bad input exits 2 with one line."""

import subprocess

import numpy as np
import pytest
from support.refusals import assert_one_line_refusal

from qc_client.processes import ros_args
from qc_client.sil_client import SilClient
from qc_model.exact_step import ActuatorTyreOptions
from qc_road.profiles import RoadProfile
from qc_tuner.backends import OfflineBackend
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.objectives import Objective
from qc_tuner.offline import passive_metrics
from qc_tuner.results import read_result
from qc_tuner.study import Job

CAR = {'plant.force_limit': 2000.0, 'plant.actuator_time_constant': 0.01,
       'plant.lookahead_time': 0.1}
TUNING = {'search_space': 'ride_weights', 'objective': 'ride', 'sampler': 'cmaes',
          'population': 4, 'iterations': 2, 'roads': ['bump'], 'duration': 1.5,
          'state_convention': 'deflection', 'validation_seeds': [], 'seed': 2,
          'record_best': False, **CAR}


def offline_costs(result):
    """Each scored candidate's cost, recomputed here on the offline backend."""
    settings = result['settings']
    assert settings['roads'] == ['bump'] and settings['duration'] == 1.5
    road = RoadProfile(**{**settings['road'], 'profile': 'bump'})  # the episode road's values
    spec = EpisodeSpec(road=road, dt=settings['dt'],
                       duration=1.5, state_convention='deflection',
                       realistic=RealisticSettings(ActuatorTyreOptions(2000.0, 0.01),
                                                   lookahead_time=0.1))
    backend = OfflineBackend([spec], Objective('ride'), {'bump': passive_metrics(spec)})
    jobs = [Job(e['name'], (), {'controller': {'law': 'preview_lq', 'ride_weights': e['values']}})
            for e in result['episodes']]
    return backend.evaluate(jobs)


def test_the_preview_law_is_tuned_over_dds_as_offline(start_set, ros_node, start_node,
                                                      tmp_path):
    start_set('/w0', plant={'autostart': False})
    output = str(tmp_path / 'preview.yaml')
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        **TUNING, 'workers': ['/w0'], 'output': output}))
    assert tuner.process.wait(400) == 0, tuner.log()[-3000:]
    result = read_result(output)
    assert result['settings']['search_space'] == 'ride_weights'
    assert result['settings']['plant']['lookahead_time'] == 0.1
    weights = result['best_parameters']['/controller:ride_weights']
    assert len(weights) == 3 and all(w > 0 for w in weights)
    assert result['best_gains'] is None
    costs = [e['cost'] for e in result['episodes']]
    np.testing.assert_allclose(costs, offline_costs(result), rtol=1e-9)
    assert result['best_cost'] == pytest.approx(min(costs), rel=1e-12)
    assert {'preview_lq', 'discrete_comfort_lqr', 'skyhook', 'comfort_lqr'} <= set(
        result['baselines'])
    comparison = result['comparison']
    assert comparison['best_without_lookahead'] not in ('preview_lq', 'tuned')
    assert 'against the best design without look-ahead' in tuner.log()
    # the MPC of the same weights beside it, over the look-ahead (0.1 s at the tuning's dt)
    mpc = result['mpc']
    assert mpc['parameters']['law'] == 'mpc'
    assert mpc['parameters']['mpc_horizon'] == round(0.1 / result['settings']['dt'])
    np.testing.assert_allclose(mpc['parameters']['ride_weights'], weights, rtol=1e-12)
    assert set(mpc['metrics']) == {'bump'} and mpc['metrics']['bump']['outcome'] == 'done'
    assert mpc['travel_peak'] == mpc['metrics']['bump']['travel_peak'] > 0
    assert np.isfinite(mpc['cost']) and mpc['cost'] != comparison['cost']['tuned']
    assert 'mpc with the same ride_weights' in tuner.log()
    node, spinner = ros_node
    client = SilClient(node, spinner, '/w0', collect=False)
    client.wait_until_connected(20.0)
    left = client.get_parameters('controller', ['law', 'ride_weights'])
    assert left['law'] == 'preview_lq'
    np.testing.assert_allclose(list(left['ride_weights']), weights, rtol=1e-12)


def test_offline_the_same_tuning_gives_the_same_costs(start_node, tmp_path):
    output = str(tmp_path / 'offline.yaml')
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        **TUNING, 'backend': 'offline', 'output': output}))
    assert tuner.process.wait(300) == 0, tuner.log()[-3000:]
    result = read_result(output)
    np.testing.assert_allclose([e['cost'] for e in result['episodes']], offline_costs(result),
                               rtol=1e-12)
    assert result['measured_by'] == 'offline'


@pytest.mark.parametrize('argument, names', [
    ('plant.lookahead_time:=-0.1', ['plant.lookahead_time', '-0.1']),
    ('pareto_points:=3', ['ride_weights', 'pareto_points']),
    ("seed_designs:=['skyhook']", ['skyhook', 'ride_weights'])])
def test_a_law_tuning_it_cannot_run_is_refused(ros_env, argument, names):
    command = ['ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', '-p', 'backend:=offline',
               '-p', 'search_space:=ride_weights', '-p', 'objective:=ride', '-p', argument]
    proc = subprocess.run(command, env=ros_env, capture_output=True, text=True, timeout=60)
    assert_one_line_refusal(proc, *names)
