"""The Pareto sweep's pieces: weightings, the non-dominated set, the picture; and a sweep run by
the tuner (offline backend) whose front is non-dominated and drawn."""

import subprocess

from matplotlib.image import imread
import numpy as np
import pytest

from qc_client.processes import ros_args
from qc_tuner.pareto import non_dominated, plot_front, weightings
from qc_tuner.results import read_result


def test_weightings_are_log_spaced_and_need_two_points():
    weights = weightings(5)
    assert weights[0] == pytest.approx(0.01) and weights[-1] == pytest.approx(100.0)
    np.testing.assert_allclose(np.diff(np.log10(weights)), 1.0)
    for bad in (1, 0, -3, 2.5, True):
        with pytest.raises(ValueError, match='pareto_points'):
            weightings(bad)


def test_non_dominated_keeps_exactly_the_points_nothing_beats_on_both():
    pairs = [(1.0, 3.0), (2.0, 2.0), (2.5, 2.5), (3.0, 1.0), (1.0, 3.0), (0.9, 4.0)]
    assert non_dominated(pairs) == [0, 1, 3, 5]
    rng = np.random.default_rng(5)
    pairs = rng.random((60, 2))
    keep = non_dominated(pairs)
    for i in range(len(pairs)):
        beaten = any((pairs[j] <= pairs[i]).all() and (pairs[j] < pairs[i]).any()
                     for j in range(len(pairs)))
        assert (i in keep) == (not beaten)


def test_the_front_is_drawn(tmp_path):
    path = tmp_path / 'front.png'
    plot_front(str(path), [(0.1, (0.8, 1.2)), (10.0, (1.1, 0.7))],
               {'passive': (1.0, 1.0), 'lqr_deflection': (1.9, 0.8)})
    image = imread(path)
    assert image.shape[0] >= 400 and len(np.unique(image.reshape(-1, image.shape[2]),
                                                   axis=0)) > 10


def test_a_sweep_writes_its_non_dominated_set_and_picture(ros_env, tmp_path):
    out = tmp_path / 'sweep.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'output': str(out), 'population': 8, 'iterations': 4,
        'objective': 'ride', 'roads': ['bump', 'iso8608'], 'search_space': 'lqr_weights',
        'state_convention': 'deflection', 'seed_designs': ['lqr'], 'pareto_points': 3})],
        env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = read_result(str(out))
    front = result['pareto']
    assert 1 <= len(front) <= 3
    # judged where the tuning is: on the roads it never saw
    assert result['pareto_roads'] == 'validation'
    roads = set(result['validation']['roads'])
    assert roads == {'bump_x0.8', 'bump_x1.2', *(f'iso8608_seed{s}' for s in
                                                  (9001, 9002, 9003, 9004))}
    passive = result['validation']['metrics']['passive']
    pairs = []
    for point in front:
        assert set(point) >= {'road_holding_weight', 'gains', 'metrics'}
        assert set(point['metrics']) == roads
        pairs.append(tuple(np.mean([point['metrics'][r][m] / passive[r][m] for r in roads])
                           for m in ('wk_rms', 'tyre_load_rms_ratio')))
    assert non_dominated(pairs) == list(range(len(pairs)))
    # the fitted baselines' families on the same roads, and any point they dominate named
    families = result['pareto_families']
    assert set(families) <= {'skyhook over c', 'comfort_lqr over rho2'} and families
    others = [(m['comfort'], m['road_holding']) for members in families.values()
              for m in members]
    others += [tuple(np.mean([result['validation']['metrics'][name][r][m] / passive[r][m]
                              for r in roads]) for m in ('wk_rms', 'tyre_load_rms_ratio'))
               for name in result['baselines']]
    for point, (a, b) in zip(front, pairs):
        beaten = any(c <= a and d <= b and (c < a or d < b) for c, d in others)
        assert beaten == (f"w = {point['road_holding_weight']:.3g}" in
                          result['pareto_dominated']), (point, result['pareto_dominated'])
    assert imread(result['pareto_plot']).shape[0] >= 400


def test_a_sweep_needs_the_ride_objective_and_two_points(ros_env, tmp_path):
    for parameters, message in (({'pareto_points': 1, 'objective': 'ride'}, 'pareto_points'),
                                ({'pareto_points': 3}, "objective 'ride'")):
        proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
            'backend': 'offline', 'output': str(tmp_path / 'x.yaml'), **parameters})],
            env=ros_env, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr
