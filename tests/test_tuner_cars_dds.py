"""``ros2 run qc_tuner tuner`` with several ``cars`` over DDS: the plant switches car between
batches, so each candidate's ITSE is the mean of the offline backend's on each car; the result
names the cars and measures the best per road and car; a malformed entry exits 2."""

from dataclasses import replace

import numpy as np
import pytest

from qc_client.processes import ros_args
from qc_model.vehicle import vehicle_preset
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.offline import offline_itse
from qc_tuner.results import read_result

CARS = ["'sprung_mass=240.0'", "'sprung_mass=420.0,suspension_damping=2500.0'"]


def test_every_candidate_is_scored_on_every_car_over_dds(start_set, start_node, tmp_path):
    start_set('/w0', plant={'autostart': False})
    output = str(tmp_path / 'cars.yaml')
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'population': 4, 'iterations': 2, 'workers': ['/w0'], 'seed': 3, 'cars': CARS,
        'validation_seeds': [], 'record_best': False, 'output': output}))
    assert tuner.process.wait(300) == 0, tuner.log()[-3000:]
    result = read_result(output)
    assert result['settings']['cars'] == {'car0': {'sprung_mass': 240.0}, 'car1': {
        'sprung_mass': 420.0, 'suspension_damping': 2500.0}}
    assert result['episodes_scored'] == 4 * 2 * 2
    table1 = vehicle_preset('table1')
    light = EpisodeSpec(vehicle=table1.with_overrides(sprung_mass=240.0))
    heavy = replace(light, vehicle=table1.with_overrides(sprung_mass=420.0,
                                                         suspension_damping=2500.0))
    gains = [e['gains'] for e in result['episodes']]
    per_car = [offline_itse(light, gains), offline_itse(heavy, gains)]
    assert not np.allclose(*per_car)
    np.testing.assert_allclose([e['itse'] for e in result['episodes']],
                               np.mean(per_car, axis=0), rtol=1e-9)
    best = result['best_metrics']
    assert sorted(best) == ['pothole@car0', 'pothole@car1']
    for label, spec in (('pothole@car0', light), ('pothole@car1', heavy)):
        assert best[label]['itse'] == pytest.approx(
            offline_itse(spec, [result['best_gains']])[0], rel=1e-9)
    assert sorted(result['baselines']['passive']) == ['pothole@car0', 'pothole@car1']


def test_a_malformed_car_is_refused_before_any_work(start_node, tmp_path):
    for cars, reason in ((['sprung_mass'], "cars entry 'sprung_mass' is not of the form"),
                         (['mass=3.0'], "'mass' is not a plant parameter a car sets"),
                         (['sprung_mass=-5.0'], 'sprung_mass = -5.0 must be > 0')):
        tuner = start_node('qc_tuner', 'tuner', ros_args('', {
            'backend': 'offline', 'cars': cars, 'output': str(tmp_path / 'bad.yaml')}))
        assert tuner.process.wait(60) == 2
        log = tuner.log()
        assert reason in log and 'Traceback' not in log, log
    assert not (tmp_path / 'bad.yaml').exists()
