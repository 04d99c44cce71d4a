"""The controller on its Kalman filter's estimate (LQG) over DDS, and a tuning on the realistic
car: the estimate against the plant's true state, on a pot-hole without noise and on an
ISO 8608 road with noisy sensors, and the tuner's result and best episode."""

import math

import numpy as np
import pytest
from support.bags import read_bag
from support.episodes import POTHOLE, connect
from support.streams import JointStateStream

from qc_client.processes import ros_args
from qc_client.sil_client import SilError
from qc_common.episode import Outcome
from qc_controller.estimator import design_estimator
from qc_controller.lqr import lqr_gains
from qc_model.conventions import StateConvention
from qc_model.vehicle import vehicle_preset
from qc_road.iso8608 import road_rate_intensity
from qc_tuner.results import read_result

CAR = vehicle_preset('table1')
LQR_DEFLECTION = [float(k) for k in lqr_gains(CAR, [1000.0] * 4, 1e-4,
                                               StateConvention.DEFLECTION)]
SENSOR_NOISE = [0.05, 0.05, 5e-4]


def true_deflection_states(result):
    p, v = result.positions, result.velocities
    return np.column_stack([p[:, 0] - p[:, 1], v[:, 0], p[:, 1] - p[:, 2], v[:, 1]])


def run_lqg(start_set, ros_node, road, plant, controller, dt):
    start_set(road=road, plant={'autostart': False, 'dt': dt, **plant},
              controller={'gains': LQR_DEFLECTION, 'state_convention': 'deflection',
                          'state_source': 'estimator', **controller})
    estimates = JointStateStream(ros_node, 'state_estimate')
    client = connect(ros_node)
    estimates.wait_matched()
    result = client.run_episode('lqg', timeout_sec=300.0)
    assert result.outcome is Outcome.DONE
    estimates.wait_for(result.status.steps + 1)
    return result, estimates


def test_without_noise_the_estimate_settles_after_a_pot_hole(start_set, ros_node):
    result, estimates = run_lqg(start_set, ros_node, POTHOLE, {'duration': 2.5},
                                {'sensor_noise': SENSOR_NOISE}, 0.001)
    truth = true_deflection_states(result)
    estimate = estimates.deflection_states(result.time)
    later = result.time >= POTHOLE['start_time'] + 2.0 - 1e-9
    assert later.sum() > 100
    state_range = truth.max(axis=0) - truth.min(axis=0)
    worst = np.abs(estimate[later] - truth[later]).max(axis=0) / state_range
    assert (worst < 0.01).all(), worst
    # the controller answers each step with -K on its estimate
    np.testing.assert_allclose(result.force, -(estimate @ np.array(LQR_DEFLECTION)),
                               rtol=1e-9, atol=1e-9 * np.abs(result.force).max())


def test_on_an_iso_road_the_error_is_what_the_filter_predicts(start_set, ros_node):
    """The rate errors are one slow common drift (about 8 s), so a run's RMS scatters about its
    expectation: 40 s runs spread by about +-0.3 of the prediction, 600 s by about +-0.05. The
    expectation itself is 0.88 of the prediction for the rates (the generated road has nothing
    below 0.22 Hz, the filter's road model does) and 1.0 for travel and tyre deflection."""
    dt, duration, burn_in = 0.005, 600.0, 10.0
    process_noise = road_rate_intensity('C', 20.0)
    road = {'profile': 'iso8608', 'iso_class': 'C', 'speed': 20.0, 'seed': 7,
            'start_time': 0.0}
    result, estimates = run_lqg(
        start_set, ros_node, road,
        {'duration': duration, 'noise_std': SENSOR_NOISE, 'noise_seed': 5},
        {'process_noise': process_noise, 'sensor_noise': SENSOR_NOISE}, dt)
    truth = true_deflection_states(result)
    estimate = estimates.deflection_states(result.time)
    settled = result.time >= burn_in
    rms = np.sqrt(np.mean((estimate[settled] - truth[settled]) ** 2, axis=0))
    predicted = design_estimator(CAR, dt, process_noise, SENSOR_NOISE).estimate_std()
    ratio = rms / predicted
    assert ((ratio > 0.75) & (ratio < 1.25)).all(), ratio


def test_a_tuning_on_the_realistic_car(start_set, start_node, tmp_path):
    start_set('/w0', plant={'autostart': False})
    output = str(tmp_path / 'realistic.yaml')
    realistic = {'plant.force_limit': 2500.0, 'plant.noise_std': SENSOR_NOISE,
                 'plant.noise_seed': 3, 'controller.state_source': 'estimator',
                 'controller.sensor_noise': SENSOR_NOISE}
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'population': 6, 'iterations': 3, 'workers': ['/w0'], 'seed': 2, 'output': output,
        'state_convention': 'deflection', 'search_space': 'lqr_weights',
        'seed_designs': ['lqr'], **realistic}))
    assert tuner.process.wait(300) == 0, tuner.log()[-3000:]
    result = read_result(output)
    settings = result['settings']
    assert settings['plant']['force_limit'] == 2500.0
    assert settings['controller']['state_source'] == 'estimator'
    # absolute heights are not estimated: the plain LQR baseline is the deflection one
    assert set(result['baselines']) == {'passive', 'lqr_deflection'}
    tuned = result['best_metrics']['pothole']['itse']
    # the LQR design is in the swarm (its Q and R are inside the weights' bounds) and the noise
    # is seeded: the tuning can only do better
    assert tuned <= result['baselines']['lqr_deflection']['pothole']['itse'] * (1 + 1e-9)
    messages = read_bag(result['best_episode']['bag'])
    applied = [m.effort[0] for m in messages['/w0/actuator_applied']]
    assert applied and max(abs(f) for f in applied) <= 2500.0
    assert len(messages['/w0/state_estimate']) == len(messages['/w0/state'])
    assert math.isfinite(tuned)


BAD_SETTINGS = [  # (changes, the value the reason must name)
    ({'state_source': 'estimator'}, "'absolute'"),  # heights are not observed
    ({'state_source': 'estimator', 'state_convention': 'deflection', 'sensor_noise': [0.1, 0.1]},
     '[0.1, 0.1]'),
    ({'sensor_noise': [0.1, 0.0, 0.1]}, '[0.1, 0.0, 0.1]'), ({'process_noise': -1.0}, '-1.0'),
    ({'road_corner_frequency': math.nan}, 'nan'), ({'state_source': 'kalman'}, "'kalman'")]


def test_bad_estimator_settings_are_refused_and_the_controller_runs_on(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.05},
              controller={'gains': [0.0] * 4})
    client = connect(ros_node)
    for changes, value in BAD_SETTINGS:
        with pytest.raises(SilError) as refused:
            client.set_parameters('controller', changes)
        reason = str(refused.value).split('}: ', 1)[1]  # the controller's own words
        assert value in reason and list(changes)[-1] in reason, reason
        kept = client.get_parameters('controller', list(changes))
        assert kept.get('state_source', 'state') == 'state'
        assert list(kept.get('sensor_noise', SENSOR_NOISE)) == SENSOR_NOISE
    assert client.run_episode('after').outcome is Outcome.DONE


def test_lqg_keeps_estimating_when_a_parameter_changes_mid_episode(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 3.0},
              controller={'gains': LQR_DEFLECTION, 'state_convention': 'deflection',
                          'state_source': 'estimator'})
    estimates = JointStateStream(ros_node, 'state_estimate')
    client = connect(ros_node)
    estimates.wait_matched()
    name = client.start_episode('changed')
    _, spinner = ros_node
    assert spinner.spin_until(lambda: client.states_received() > 300, 30.0)
    changed_gains = [0.9 * k for k in LQR_DEFLECTION]
    client.set_parameters('controller', {'gains': changed_gains, 'sensor_noise': [0.1] * 3})
    result = client.wait_for_episode(name)
    assert result.outcome is Outcome.DONE
    estimates.wait_for(result.status.steps + 1)
    estimate = estimates.deflection_states(result.time)
    late = result.time > 2.5
    # the new gains act on an estimate that still follows the car
    np.testing.assert_allclose(result.force[late], -(estimate[late] @ np.array(changed_gains)),
                               rtol=1e-9, atol=1e-6)
    truth = true_deflection_states(result)
    state_range = truth.max(axis=0) - truth.min(axis=0)
    assert (np.abs(estimate[late] - truth[late]).max(axis=0) < 0.01 * state_range).all()
