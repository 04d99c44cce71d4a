"""Faults: each node SIGKILLed mid-episode and started again. The plant names the input that
stopped; the next episode is whole and exact; a recorder's bag of it all stays readable; a tuner
whose controller is killed and restarted re-runs the episode and scores nothing from partial
data."""

import os
import signal

import numpy as np
import pytest
from support.bags import read_bag
from support.episodes import LQR_K, POTHOLE, assert_matches_exact_integration
from support.tuning import assert_scored_once_and_as_offline

from qc_bag.record import RECORDER_READY
from qc_client.processes import ros_args
from qc_client.sil_client import SilClient
from qc_common import topics
from qc_common.episode import Outcome
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.results import read_result

# the plant waits input_timeout for its peers at a start too, and discovery takes up to ~5 s
# here: 2 s once ended a start as 'road and controller not connected' before the kill
PLANT = {'autostart': False, 'duration': 1.0, 'input_timeout': 6.0}


def kill(node_process):
    os.killpg(node_process.process.pid, signal.SIGKILL)
    node_process.process.wait(10)


def restart(start_node, name, parameters):
    package = {'road': 'qc_road', 'plant': 'qc_plant', 'controller': 'qc_controller'}[name]
    return start_node(package, name, ros_args('', parameters))


@pytest.mark.parametrize('victim, missing', [('road', 'road sample'),
                                             ('controller', 'actuator force')])
def test_a_killed_input_node_ends_the_episode_as_input_timeout(start_set, start_node, ros_node,
                                                               victim, missing):
    parameters = {'road': POTHOLE, 'controller': {'gains': LQR_K}}
    sil_set = start_set(road=POTHOLE, controller={'gains': LQR_K},
                        plant={**PLANT, 'duration': 60.0, 'real_time_factor': 1.0})
    node, spinner = ros_node
    client = SilClient(node, spinner)
    client.wait_until_connected(20.0)
    name = client.start_episode('doomed')
    assert spinner.spin_until(lambda: client.states_received() > 200, 20.0)
    kill(next(n for n in sil_set.nodes if n.name == victim))
    assert spinner.spin_until(lambda: client.episode_finished(name) is not None, 20.0)
    status = client.episode_finished(name)
    assert status.outcome is Outcome.INPUT_TIMEOUT and missing in status.reason
    restart(start_node, victim, parameters[victim])
    client.wait_until_connected(20.0)
    client.set_parameters('plant', {'duration': 1.0, 'real_time_factor': 0.0})
    assert_matches_exact_integration(client.run_episode('after', 60.0), np.array(LQR_K),
                                     'absolute')


def test_a_killed_plant_restarted_runs_again_and_the_bag_stays_readable(
        start_set, start_node, ros_node, tmp_path):
    sil_set = start_set(road=POTHOLE, controller={'gains': LQR_K},
                        plant={**PLANT, 'duration': 60.0, 'real_time_factor': 1.0})
    bag = tmp_path / 'bag'
    recorder = start_node('qc_bag', 'record',
                          [f'/{t}' for t in topics.EPISODE_TOPICS[:4]] + ['-o', str(bag)])
    node, spinner = ros_node
    client = SilClient(node, spinner)
    client.wait_until_connected(20.0)
    assert recorder.wait_for_output(RECORDER_READY, 30.0, spinner.spin_some)
    client.start_episode('doomed')
    assert spinner.spin_until(lambda: client.states_received() > 200, 20.0)
    kill(next(n for n in sil_set.nodes if n.name == 'plant'))
    restart(start_node, 'plant', {**PLANT})
    client.wait_until_connected(20.0)
    result = client.run_episode('after', 60.0)
    assert_matches_exact_integration(result, np.array(LQR_K), 'absolute')
    assert recorder.stop() == 0
    states = read_bag(bag)['/state']
    # the killed episode's states up to the kill, then the whole new one
    assert len(states) >= 200 + 1001
    assert all(np.isfinite(m.position).all() and np.isfinite(m.velocity).all() for m in states)


def test_a_tuner_reruns_the_episode_of_a_killed_and_restarted_controller(start_set, start_node,
                                                                         tmp_path):
    sil_set = start_set('/w0', plant={'autostart': False, 'input_timeout': 2.0})
    output = tmp_path / 'tune.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'workers': ['/w0'], 'population': 6, 'iterations': 3, 'output': str(output),
        'record_best': False, 'answer_timeout': 10.0}))
    assert tuner.wait_for_output('iteration 1/3', 120), tuner.log()[-2000:]
    controller = next(n for n in sil_set.nodes if n.name == 'controller')
    kill(controller)
    start_node('qc_controller', 'controller', ros_args('/w0'))
    assert tuner.process.wait(240) == 0, tuner.log()[-3000:]
    # killed during an episode, that episode runs again; killed while the tuner waited for the
    # gains to be taken, it asks again
    assert any(recovery in tuner.log() for recovery in ('runs again', 'ended input_timeout',
                                                        'asking again')), tuner.log()[-3000:]
    result = read_result(str(output))
    assert result['workers']['dropped'] == []
    assert_scored_once_and_as_offline(result, EpisodeSpec(), 18)
