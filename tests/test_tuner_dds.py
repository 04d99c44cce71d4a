"""``ros2 run qc_tuner tuner`` against real node sets over DDS: the result file, ITSE equal to the
offline backend's, the recorded best episode, a worker lost mid-run, and kill-and-resume."""

import json
import math
import os
import signal

import numpy as np
import pytest
from support.bags import read_bag
from support.ros2cli import poll
from support.tuning import assert_scored_once_and_as_offline

from qc_client.processes import ros_args
from qc_client.sil_client import SilClient
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.offline import offline_itse
from qc_tuner.results import read_result

SMALL = {'population': 6, 'iterations': 3}
IDLE_PLANT = {'autostart': False}


def run_tuner(start_node, tmp_path, name, **parameters):
    params = {**SMALL, 'output': str(tmp_path / f'{name}.yaml'), **parameters}
    return start_node('qc_tuner', 'tuner', ros_args('', params)), params['output']


def finish(tuner, timeout=240):
    assert tuner.process.wait(timeout) == 0, tuner.log()[-3000:]
    return tuner


def test_tuning_over_the_middleware(start_set, start_node, tmp_path):
    start_set('/w0', plant=IDLE_PLANT)
    tuner, output = run_tuner(start_node, tmp_path, 'tune', workers=['/w0'], seed=4)
    log = finish(tuner).log()
    result = read_result(output)
    spec = EpisodeSpec()  # the tuner's default episode
    assert result['settings']['dt'] == spec.dt and result['settings']['duration'] == spec.duration
    assert result['settings']['itse_signal'] == 'z1-zr' and result['seed'] == 4
    assert {'profile': 'pothole', 'amplitude': 0.1, 'start_time': 0.5}.items() \
        <= result['settings']['road'].items()
    assert len(result['history']) == 3 and result['episodes_scored'] == 18
    assert_scored_once_and_as_offline(result, spec, 18)
    best = offline_itse(spec, [result['best_gains']])[0]
    assert result['best_itse'] == pytest.approx(best, rel=1e-9)
    assert result['best_itse'] == min(e['itse'] for e in result['episodes'])
    for i in (1, 2, 3):
        line = next(t for t in log.splitlines() if f'iteration {i}/3: best ITSE' in t)
        assert 'K = [' in line and 'episodes/s' in line and 'ETA' in line
    assert result['versions']['numpy'] == np.__version__
    # the best episode, run again and recorded: the same ITSE, every state, its gains
    best_episode = result['best_episode']
    assert best_episode['outcome'] == 'done' and best_episode['itse'] == result['best_itse']
    messages = read_bag(best_episode['bag'])
    assert len(messages['/w0/state']) == spec.steps + 1
    settings = [json.loads(m.data) for m in messages['/w0/episode_settings']]
    assert [s['episode'] for s in settings] == ['tuned_best_pothole']  # one per road
    assert settings[0]['nodes']['controller']['gains'] == result['best_gains']
    assert settings[0]['nodes']['plant']['dt'] == spec.dt


def test_scores_from_the_trajectory_equal_the_scores_from_the_streams(start_set, start_node,
                                                                    tmp_path):
    """``score_from`` trajectory (the default: no third reader of the loop) and state score
    every candidate of the same seeded run the same, to the last bit."""
    start_set('/w0', plant=IDLE_PLANT)
    results = {}
    for source in ('trajectory', 'state'):
        tuner, output = run_tuner(start_node, tmp_path, source, workers=['/w0'], seed=11,
                                  score_from=source, record_best=False)
        finish(tuner)
        results[source] = read_result(output)
    by_trajectory, by_streams = results['trajectory'], results['state']
    assert len(by_trajectory['episodes']) == 18
    assert [(e['gains'], e['itse']) for e in by_trajectory['episodes']] \
        == [(e['gains'], e['itse']) for e in by_streams['episodes']]
    assert by_trajectory['best_cost'] == by_streams['best_cost']
    assert (by_trajectory['score_from'], by_streams['score_from']) == ('trajectory', 'state')


def test_a_worker_whose_controller_dies_is_dropped(start_set, start_node, tmp_path):
    start_set('/w0', plant=IDLE_PLANT)
    doomed = start_set('/w1', plant={**IDLE_PLANT, 'input_timeout': 2.0})
    tuner, output = run_tuner(start_node, tmp_path, 'two', workers=['/w0', '/w1'],
                              answer_timeout=2.0, record_best=False)
    assert tuner.wait_for_output('iteration 1/3', 120), tuner.log()[-3000:]
    controller = next(n for n in doomed.nodes if n.name == 'controller')
    os.killpg(controller.process.pid, signal.SIGKILL)
    log = finish(tuner).log()
    result = read_result(output)
    assert 'dropped worker /w1' in log
    assert [d.split(':')[0] for d in result['workers']['dropped']] == ['/w1']
    assert_scored_once_and_as_offline(result, EpisodeSpec(), 18)
    workers = [e['worker'] for e in result['episodes']]
    assert set(workers[:6]) == {'/w0', '/w1'}  # both worked before the kill
    assert set(workers[12:]) == {'/w0'}


def test_losing_the_only_worker_names_the_checkpoint_and_the_resume_command(
        start_set, start_node, tmp_path):
    doomed = start_set('/w0', plant={**IDLE_PLANT, 'input_timeout': 2.0})
    tuner, output = run_tuner(start_node, tmp_path, 'lost', workers=['/w0'],
                              answer_timeout=2.0, record_best=False)
    assert tuner.wait_for_output('iteration 1/3', 120), tuner.log()[-3000:]
    controller = next(n for n in doomed.nodes if n.name == 'controller')
    os.killpg(controller.process.pid, signal.SIGKILL)
    assert tuner.process.wait(120) == 1, tuner.log()[-3000:]
    last = tuner.log().strip().splitlines()[-1]
    checkpoint = output + '.checkpoint.json'
    assert 'every worker set stopped answering' in last
    assert f'saved in {checkpoint}' in last and f'-p output:={output} -p resume:=true' in last
    assert os.path.isfile(checkpoint) and not os.path.exists(output)


def test_a_killed_tuning_resumes_to_the_identical_result(start_set, start_node, tmp_path):
    start_set('/w0', plant=IDLE_PLANT)
    whole, whole_output = run_tuner(start_node, tmp_path, 'whole', workers=['/w0'],
                                    record_best=False)
    finish(whole)
    killed, output = run_tuner(start_node, tmp_path, 'killed', workers=['/w0'],
                               record_best=False)
    assert killed.wait_for_output('iteration 1/3', 120), killed.log()[-3000:]
    os.killpg(killed.process.pid, signal.SIGKILL)
    killed.process.wait(10)
    assert not os.path.exists(output)
    resumed, _ = run_tuner(start_node, tmp_path, 'killed', workers=['/w0'], record_best=False,
                           resume=True)
    assert 'resuming' in finish(resumed).log()
    a, b = read_result(whole_output), read_result(output)
    for key in ('best_gains', 'best_itse', 'history', 'runs', 'seed', 'settings'):
        assert a[key] == b[key], key
    assert [(e['name'], e['gains'], e['itse']) for e in a['episodes']] == \
        [(e['name'], e['gains'], e['itse']) for e in b['episodes']]
    assert math.isfinite(b['best_itse'])


@pytest.mark.parametrize('stop_signal', [signal.SIGINT, signal.SIGKILL])
def test_a_tuning_stopped_while_it_records_resumes_and_records_again(start_set, start_node,
                                                                     tmp_path, stop_signal):
    """What the tuner's own Ctrl-C message says to run works: the bag the stopped run began
    is replaced, not refused, and holds the re-run once."""
    start_set('/w0', plant=IDLE_PLANT)
    stopped, output = run_tuner(start_node, tmp_path, 'rec', workers=['/w0'])
    assert stopped.wait_for_output('recording the best gains', 180), stopped.log()[-3000:]
    bag = str(tmp_path / 'rec_best')
    poll(lambda: os.path.isdir(bag) or stopped.process.poll() is not None, timeout=60)
    os.killpg(stopped.process.pid, stop_signal)
    code = stopped.process.wait(30)
    assert os.path.isdir(bag) and not os.path.exists(output), stopped.log()[-3000:]
    if stop_signal == signal.SIGINT:
        assert code == 0 and '-p resume:=true' in stopped.log(), stopped.log()[-3000:]
    resumed, _ = run_tuner(start_node, tmp_path, 'rec', workers=['/w0'], resume=True)
    log = finish(resumed).log()
    assert f"the best episodes' bag {bag} of the run stopped is recorded again" in log, log
    result = read_result(output)
    messages = read_bag(result['best_episode']['bag'])
    assert [json.loads(m.data)['episode'] for m in messages['/w0/episode_settings']] == \
        ['tuned_best_pothole']
    assert len(messages['/w0/state']) == EpisodeSpec().steps + 1


def test_two_tuners_on_one_set_name_the_preemption_not_a_silent_set(start_set, start_node,
                                                                    tmp_path):
    """Each start of one preempts the other's running episode: what they say is that, never
    that the set stopped answering."""
    start_set('/w0', plant=IDLE_PLANT)
    first, _ = run_tuner(start_node, tmp_path, 'first', workers=['/w0'], record_best=False,
                         iterations=30, validation_seeds=[])
    assert first.wait_for_output('iteration 1/30', 120), first.log()[-3000:]
    second, _ = run_tuner(start_node, tmp_path, 'second', workers=['/w0'], record_best=False,
                          iterations=30, validation_seeds=[])
    codes = [first.process.wait(600), second.process.wait(600)]
    logs = [first.log(), second.log()]
    # the later one warns of the other's starts if the graph shows them when it connects
    # (discovery may still be under way then); each preemption names them in any case
    for line in logs[1].splitlines():
        if 'also publish start_episode' in line:
            assert '/tuner (another of this name)' in line, line
    assert any('preempted by another client starting episodes on the set' in log
               for log in logs), logs[0][-2000:] + logs[1][-2000:]
    for code, log in zip(codes, logs):
        assert 'stopped answering' not in log, log[-3000:]
        if code != 0:
            last = log.strip().splitlines()[-1]
            assert code == 1 and 'another client took every worker set' in last, last


def test_gains_someone_else_sets_during_a_tuning_are_noticed_and_the_episode_runs_again(
        start_set, start_node, ros_node, tmp_path):
    """The issue's interference: a client sets the controller's gains every second while a
    tuning runs. Each episode it reaches is run again (its forces are not -K x of the
    candidate), so every cost in the result is its candidate's, as offline."""
    node, spinner = ros_node
    start_set('/w0', plant=IDLE_PLANT)
    meddler = SilClient(node, spinner, '/w0', collect=False)
    meddler.wait_until_connected(30.0)
    tuner, output = run_tuner(start_node, tmp_path, 'meddled', workers=['/w0'],
                              record_best=False, validation_seeds=[])
    assert tuner.wait_for_output('iteration 1/3', 120), tuner.log()[-3000:]
    while tuner.process.poll() is None and 'iteration 3/3' not in tuner.log():
        meddler.set_parameters('controller', {'gains': [5000.0, 100.0, 0.0, 0.0]}, 10.0)
        spinner.spin_until(lambda: tuner.process.poll() is not None
                           or 'iteration 3/3' in tuner.log(), 1.0)
    assert tuner.process.wait(120) == 0, tuner.log()[-3000:]
    log = tuner.log()
    assert "another client set the controller's gains during it" in log, log[-3000:]
    result = read_result(output)
    assert_scored_once_and_as_offline(result, EpisodeSpec(), 18)
    # a set that lands in the best's re-run (just after the search) is said, not hidden
    if 'best_remeasured_cost' in result:
        assert 'the best, run again, costs' in log, log[-3000:]


def test_a_cmaes_tuning_over_the_middleware_scores_as_offline_and_names_its_sampler(
        start_set, start_node, tmp_path):
    start_set('/w0', plant=IDLE_PLANT)
    tuner, output = run_tuner(start_node, tmp_path, 'cmaes', workers=['/w0'], seed=4,
                              sampler='cmaes', record_best=False)
    log = finish(tuner).log()
    result = read_result(output)
    assert result['sampler'] == 'cmaes' and result['settings']['sampler'] == 'cmaes'
    assert 'by CMA-ES (pycma): 1 run(s) x 3 iterations x 6 candidates' in log
    assert_scored_once_and_as_offline(result, EpisodeSpec(), 18)
    assert result['best_itse'] == min(e['itse'] for e in result['episodes'])


def test_bad_tuner_parameters_are_refused_with_a_reason(start_node, tmp_path):
    for params, reason in (({'variant': 'swarm'}, "variant = 'swarm' is not allowed"),
                           ({'sampler': 'tpe'}, "sampler = 'tpe' is not allowed; allowed: "
                            "'pso', 'cmaes', 'random'"),
                           ({'sampler': 'cmaes', 'population': 1}, 'population >= 2'),
                           ({'lower_bounds': [0.0, 0.0]}, 'lower'),
                           ({'itse_signal': 'z9'}, "itse_signal = 'z9'"),
                           ({'dt': 0.0012345678901}, 'whole number of nanoseconds')):
        tuner, _ = run_tuner(start_node, tmp_path, 'bad', backend='offline', **params)
        assert tuner.process.wait(60) == 2
        assert reason in tuner.log() and 'Traceback' not in tuner.log(), tuner.log()
