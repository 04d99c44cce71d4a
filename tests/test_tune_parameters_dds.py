"""``tune``: any double parameters of any node tuned over DDS. A controller of the user's own
(the example package's skyhook, plain rclpy) tuned in the loop with road and plant, its tuned
value judged from the plant's bag with the tests' own Wk filter; qc_controller's LQR weights
tuned through ``tune`` scoring as ``search_space: lqr_weights``; bad entries refused."""

import math
import re
import subprocess

import numpy as np
import pytest
from support.bags import bag_episodes, episode_arrays
from support.refusals import assert_one_line_refusal
from support.ride import body_acceleration, wk_rms

from qc_client.processes import ros_args
from qc_tuner.results import read_result

NAMESPACE = '/w0'
C_SKY_DEFAULT, C_SKY_BOUNDS = 1000.0, (0.0, 1e4)  # the example's default; the tuned range
EPISODE = {'duration': 2.0, 'road.profile': 'iso8608'}


def quoted(entries):
    """``tune`` entries as a ``-p`` value takes them: YAML strings (a bare ``[`` or ``:``
    would be YAML syntax)."""
    return [f"'{entry}'" for entry in entries]


def skyhook_force(c_sky, velocities):
    """The example's law, by the tests: -c z1' while z1' (z1' - z2') > 0, else 0."""
    body, wheel = velocities[:, 0], velocities[:, 1]
    return np.where(body * (body - wheel) > 0.0, -c_sky * body, 0.0)


def finish(tuner, timeout=400):
    assert tuner.process.wait(timeout) == 0, tuner.log()[-4000:]
    return tuner.log()


def test_a_controller_of_ones_own_is_tuned_over_dds_and_rides_better(start_node, tmp_path):
    plant_bag = tmp_path / 'plant_bag'
    start_node('qc_road', 'road', ros_args(NAMESPACE))
    plant = start_node('qc_plant', 'plant', ros_args(NAMESPACE, {
        'autostart': False, 'record_bag': str(plant_bag)}))
    start_node('qc_example_skyhook', 'skyhook', ros_args(NAMESPACE))
    output = tmp_path / 'skyhook.yaml'
    low, high = C_SKY_BOUNDS
    log = finish(start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': [NAMESPACE], 'controller': 'skyhook', 'objective': 'ride',
        'tune': quoted([f'/skyhook:c_sky:{low}:{high}']), 'population': 6, 'iterations': 3,
        'output': str(output), 'validation_seeds': [], **EPISODE})))
    result = read_result(str(output))
    tuned = result['best_parameters']['/skyhook:c_sky']
    assert low <= tuned <= high and tuned != C_SKY_DEFAULT
    assert result['start_values'] == [C_SKY_DEFAULT] and result['controller'] == 'skyhook'
    assert result['settings']['tune'] == [f'/skyhook:c_sky:{low!r}:{high!r}']
    assert result['best_cost'] < result['start_cost'], result
    assert re.search(r'iteration 3/3: best cost [0-9.]+ /skyhook:c_sky = ', log), log
    assert 'best_gains' not in result or result['best_gains'] is None
    assert 'comparison' in result  # judged against the baselines, said in words
    assert re.search(r'tuned /skyhook:c_sky = [0-9.e+]+ \(cost ', log), log[-3000:]

    # from the plant's own bag (closed as the plant stops): the values at start and the tuned
    # value, each as the example's law says, the tuned one with the lower Wk RMS by the tests'
    # own filter
    plant.stop()
    episodes = bag_episodes(str(plant_bag), NAMESPACE)
    dt, steps = result['settings']['dt'], result['settings']['steps']
    start = next(name for name in episodes if name.startswith('start_values~'))
    best = next(name for name in episodes if name.startswith('tuned_best_iso8608#'))
    wk = {}
    for name, c_sky in ((start, C_SKY_DEFAULT), (best, tuned)):
        time, positions, velocities, command, _ = episode_arrays(episodes[name], steps,
                                                                 round(dt * 1e9))
        np.testing.assert_allclose(command, skyhook_force(c_sky, velocities), rtol=1e-12,
                                   atol=1e-9, err_msg=name)
        wk[name] = wk_rms(time, body_acceleration(positions, velocities, command))
    assert wk[best] < wk[start], wk
    assert result['best_metrics']['iso8608']['wk_rms'] == pytest.approx(wk[best], rel=1e-6)
    assert result['best_cost'] / result['start_cost'] == pytest.approx(wk[best] / wk[start],
                                                                       rel=1e-6)


@pytest.mark.parametrize('entry, expected', [('/controller:lqr_r:1.0e-6:1.0e-2:log', 1e-4),
                                             ('/controller:lqr_q_diag[2]:1.0:1.0e6:log', 1e3)])
def test_the_values_at_start_are_the_users_and_are_scored(start_set, start_node, tmp_path,
                                                          entry, expected):
    """The controller started with the user's LQR weights: the tuning reads them before it
    sets the worker up, scores them as the start design (lqr_r kept, not the tuner's 0) and
    seeds a particle there."""
    weights = {'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4}
    start_set(NAMESPACE, plant={'autostart': False}, controller=weights)
    output = tmp_path / 'start.yaml'
    log = finish(start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': [NAMESPACE], 'tune': quoted([entry]), 'population': 4, 'iterations': 2,
        'record_best': False, 'validation_seeds': [], 'duration': 1.0,
        'output': str(output)})))
    result = read_result(str(output))
    assert result['start_values'] == [expected], result['start_values']
    assert f'one particle starts from the values at start, [{expected!r}]' in log, log[-3000:]
    # the user's design was scored (a finite cost), and the seeded search never ends worse
    assert math.isfinite(result['start_cost'])
    assert result['best_cost'] <= result['start_cost'], result


def test_lqr_weights_tuned_through_tune_score_as_the_lqr_weights_search_space(
        start_set, start_node, tmp_path):
    start_set(NAMESPACE, plant={'autostart': False})
    common = {'workers': [NAMESPACE], 'population': 5, 'iterations': 3, 'seed': 7,
              'record_best': False, 'validation_seeds': [], 'duration': 1.0}
    results = {}
    by_space = tmp_path / 'lqr_weights.yaml'
    finish(start_node('qc_tuner', 'tuner', ros_args('', {
        **common, 'search_space': 'lqr_weights', 'seed_designs': ['lqr'],
        'output': str(by_space)})))
    results['lqr_weights'] = read_result(str(by_space))
    by_tune = tmp_path / 'tune.yaml'
    finish(start_node('qc_tuner', 'tuner', ros_args('', {
        **common, 'output': str(by_tune),
        'tune': quoted([f'/controller:lqr_q_diag[{i}]:1e-2:1e8:log' for i in range(4)]
                       + ['/controller:lqr_r:1e-10:1e-2:log']),
        'seed_parameters': [1000.0] * 4 + [1e-4]})))
    results['tune'] = read_result(str(by_tune))
    space, tune = results['lqr_weights'], results['tune']
    assert tune['best_cost'] == pytest.approx(space['best_cost'], rel=1e-9, abs=0.0)
    costs = [[e['itse'] for e in r['episodes']] for r in (space, tune)]
    np.testing.assert_allclose(costs[1], costs[0], rtol=1e-9, atol=0.0)
    # the controller's gains with the tuned weights: the same K the search space designed
    np.testing.assert_allclose(tune['best_gains'], space['best_gains'], rtol=1e-9)
    q = tune['best_parameters']['/controller:lqr_q_diag']
    assert len(q) == 4 and tune['best_parameters']['/controller:lqr_r'] > 0


# connect_timeout: a set up in time ends the wait at once; the absent node is waited for that
# long, so its case waits for the set's plant to be up first (discovery here takes up to ~5 s)
@pytest.mark.parametrize('entry, words, connect_timeout', [
    ('/controller:gains[4]:0:1', ['index 4 is out of range', '[0] .. [3]'], 60.0),
    ('/controller:no_such:0:1', ['node /controller has no parameter', "'no_such'"], 60.0),
    ('/controller:state_convention:0:1', ['string parameter'], 60.0),
    ('/controller:gains:0:1', ['array of 4 doubles'], 60.0),
    ('/nobody:c:0:1', ['tune names node /nobody', 'did not answer', 'controller'], 10.0),
])
def test_an_entry_a_node_of_the_set_cannot_take_is_refused(start_set, ros_env, tmp_path,
                                                            entry, words, connect_timeout):
    sil_set = start_set(NAMESPACE, plant={'autostart': False})
    plant = next(node for node in sil_set.nodes if node.name == 'plant')
    assert plant.wait_for_output('plant ready', 30.0), plant.log()
    output = tmp_path / 'out' / 'refused.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'workers': [NAMESPACE], 'tune': quoted([entry]), 'output': str(output),
        'connect_timeout': connect_timeout})], env=ros_env, capture_output=True, text=True,
        timeout=180)
    line = assert_one_line_refusal(proc, *words)
    assert line.startswith('tuner: error: tune'), line
    assert not output.parent.exists()  # refused before anything is made


@pytest.mark.parametrize('entries, words', [
    (['/controller:lqr_r:1e-2:1e-2:log'], ['LOW 1e-2 must be below HIGH 1e-2']),
    (['/controller:lqr_r:0:1e-2:log'], ['log scale needs LOW > 0']),
    (['/controller:lqr_r:0:1', '/controller:lqr_r:0:2'], ['/controller:lqr_r more than once']),
    (['controller lqr_r 0 1'], ['NODE:PARAM[INDEX]:LOW:HIGH']),
    # what the tuner sets on every worker for the episode: the test, not the design
    (['/plant:duration:0:0.01'], ['/plant:duration', 'duration = 3.0', 'sets on every worker']),
    (['/controller:lqr_r:0:1', '/plant:dt:0.001:0.01'], ['/plant:dt', 'dt = 0.004']),
    (['/plant:sprung_mass:100:500'], ['/plant:sprung_mass', 'set it on the tuner']),
    (['/road:amplitude:0.01:0.2'], ['/road:amplitude', 'amplitude = 0.1']),
])
def test_a_malformed_entry_is_refused_before_any_set_is_asked(ros_env, tmp_path, entries,
                                                              words):
    output = tmp_path / 'out' / 'refused.yaml'
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'tune': quoted(entries), 'output': str(output)})], env=ros_env, capture_output=True,
        text=True, timeout=120)
    assert_one_line_refusal(proc, 'tune', *words)
    assert not output.parent.exists()


def test_the_main_job_runs_a_controller_of_ones_own_and_the_report_names_it(
        start_node, ros_env, tmp_path):
    start_node('qc_example_skyhook', 'skyhook', ros_args('/sil', {'c_sky': 1500.0}))
    logs = tmp_path / 'logs'
    out = subprocess.run(['ros2', 'run', 'qc_bringup', 'sil', '--controllers', 'external:skyhook',
                          '--roads', 'pothole,bump', '--duration', '1.0', '--tune', 'none',
                          '--recordings', str(tmp_path / 'recordings'), '--run-name', 'own',
                          '--log-dir', str(logs)],
                         env=ros_env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert not list(logs.glob('*controller*')), sorted(p.name for p in logs.iterdir())
    for road in ('pothole', 'bump'):
        assert re.search(rf'^{road}_external_skyhook: done, 1000 steps .* your controller '
                         r'/sil/skyhook$', out.stdout, re.M), out.stdout
    report = (tmp_path / 'recordings' / 'own' / 'report' / 'report.md').read_text()
    assert report.count('| yours: /sil/skyhook (c_sky 1500) |') == 2, report
    # the plant's bag: each force the example's law of the state it answers, c_sky 1500
    episodes = bag_episodes(str(tmp_path / 'recordings' / 'own'), '/sil')
    assert sorted(episodes) == ['bump_external_skyhook', 'pothole_external_skyhook']
    for name, episode in episodes.items():
        _, _, velocities, command, _ = episode_arrays(episode, 1000, 1_000_000)
        np.testing.assert_allclose(command, skyhook_force(1500.0, velocities), rtol=1e-12,
                                   atol=1e-9, err_msg=name)


def test_an_external_controller_runs_alone(ros_env, tmp_path):
    proc = subprocess.run(['ros2', 'run', 'qc_bringup', 'sil', '--controllers',
                           'lqr_absolute,external:skyhook', '--recordings',
                           str(tmp_path / 'r')], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert_one_line_refusal(proc, 'external:NODE runs alone', 'lqr_absolute')
    assert not (tmp_path / 'r').exists()


def test_a_candidate_a_node_refuses_costs_inf_and_is_logged_once(start_set, start_node,
                                                                  tmp_path):
    # lqr_r below 0 is outside the controller's declared range: about half the candidates
    start_set(NAMESPACE, plant={'autostart': False},
              controller={'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4})
    output = tmp_path / 'refusals.yaml'
    log = finish(start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': [NAMESPACE], 'tune': quoted(['/controller:lqr_r:-1e-2:1e-2']),
        'population': 6, 'iterations': 2, 'duration': 1.0, 'record_best': False,
        'validation_seeds': [], 'output': str(output)})))
    result = read_result(str(output))
    refused = [e for e in result['episodes'] if e['values'][0] < 0]
    assert refused and all(e['itse'] == float('inf') for e in refused), result['episodes']
    assert all(math.isfinite(e['itse']) for e in result['episodes'] if e['values'][0] > 0)
    assert result['refused_candidates'] == {'controller': len(refused)}
    assert log.count('refused a candidate, which costs +inf') == 1, log[-3000:]
    assert result['best_parameters']['/controller:lqr_r'] > 0


def test_a_tuning_whose_every_candidate_is_refused_says_so(start_set, start_node, tmp_path):
    start_set(NAMESPACE, plant={'autostart': False})  # lqr_r 0: no Q > 0 is a design
    output = tmp_path / 'none.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': [NAMESPACE], 'tune': quoted(['/controller:lqr_q_diag[0]:1:10']),
        'population': 3, 'iterations': 1, 'duration': 1.0, 'output': str(output)}))
    assert tuner.process.wait(240) == 1, tuner.log()[-3000:]
    lines = [line for line in tuner.log().splitlines() if line.startswith('tuner: ')]
    assert lines == [f'tuner: no candidate had a finite cost (/controller refused 3): widen or '
                     f'move the tune bounds; the tuning is in {output}'], tuner.log()[-3000:]
    assert 'Traceback' not in tuner.log() and output.exists()
