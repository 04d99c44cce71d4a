"""Episode outcomes and life cycle over DDS: autostart, /clock, timeouts, divergence,
preemption, repeated names, road and vehicle parameters applying from the next episode."""

import json

import numpy as np
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from support.episodes import DT, LQR_K, POTHOLE, assert_matches_exact_integration, connect
from support.reference_model import TABLE1, closed_loop_trajectory

from qc_common.episode import Outcome
from qc_common.qos import EPISODE_QOS, STREAM_QOS


def test_autostart_runs_three_plain_ros2_runs_and_publishes_clock(start_node, ros_node):
    node, spinner = ros_node
    statuses, clock = [], []
    status_sub = node.create_subscription(String, 'episode_status', lambda m: statuses.append(
        json.loads(m.data)), EPISODE_QOS)
    clock_sub = node.create_subscription(Clock, '/clock', lambda m: clock.append(
        m.clock.sec * 10**9 + m.clock.nanosec), STREAM_QOS)
    start_node('qc_road', 'road')
    start_node('qc_plant', 'plant', ['--ros-args', '-p', 'duration:=2.0',
                                     '-p', 'real_time_factor:=2.0'])
    # the controller last, once this test listens: its arrival starts the episode
    assert spinner.spin_until(lambda: status_sub.get_publisher_count() >= 1
                              and clock_sub.get_publisher_count() >= 1, 20.0)
    start_node('qc_controller', 'controller', ['--ros-args', '-p', f'gains:={LQR_K}'])
    assert spinner.spin_until(lambda: any(s['event'] == 'finished' for s in statuses), 60.0)
    finished = [s for s in statuses if s['event'] == 'finished']
    assert finished[0]['outcome'] == 'done' and finished[0]['steps'] == 2000
    # /clock follows sim time (its last ticks may still be in flight); the paced run took
    # about a second of wall time
    assert spinner.spin_until(lambda: clock and clock[-1] == 2_000_000_000, 5.0)
    assert clock == sorted(clock)
    assert 0.9 < finished[0]['wall_time'] < 3.0


def test_no_controller_is_an_input_timeout(start_node, ros_node):
    start_node('qc_road', 'road')
    start_node('qc_plant', 'plant', ['--ros-args', '-p', 'autostart:=false',
                                     '-p', 'input_timeout:=0.5'])
    node, spinner = ros_node
    statuses = []
    node.create_subscription(String, 'episode_status', lambda m: statuses.append(
        json.loads(m.data)), EPISODE_QOS)
    start = node.create_publisher(String, 'start_episode', EPISODE_QOS)
    assert spinner.spin_until(lambda: start.get_subscription_count() >= 1, 20.0)
    start.publish(String(data='lonely'))
    assert spinner.spin_until(lambda: statuses, 20.0)
    assert statuses[-1]['outcome'] == Outcome.INPUT_TIMEOUT.value
    assert statuses[-1]['episode'] == 'lonely' and 'not connected' in statuses[-1]['reason']


def test_diverged_preempted_repeated_names_and_next_episode_parameters(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 1.0,
                                   'divergence_limit': 0.15})
    client = connect(ros_node)
    # a destabilising K: the body runs away and the episode ends early as diverged
    client.set_parameters('controller', {'gains': [-60000.0, 0.0, 0.0, 0.0]})
    result = client.run_episode('wild')
    assert result.outcome is Outcome.DIVERGED and result.status.steps < 1000
    assert np.isfinite(result.positions).all() and len(result.time) == result.status.states
    # preempted: a second start while the first runs
    client.set_parameters('controller', {'gains': LQR_K})
    client.set_parameters('plant', {'duration': 30.0, 'real_time_factor': 1.0,
                                    'divergence_limit': 10.0})
    node, spinner = ros_node
    second_start = node.create_publisher(String, 'start_episode', EPISODE_QOS)
    assert spinner.spin_until(lambda: second_start.get_subscription_count() >= 1, 20.0)
    first = client.start_episode('long')
    assert spinner.spin_until(lambda: client.states_received() > 100, 20.0), 'long runs'
    second_start.publish(String(data='short'))
    client.spinner.spin_until(lambda: client.episode_finished(first) is not None, 10.0)
    assert client.episode_finished(first).outcome is Outcome.PREEMPTED
    client.stop_episode('short')
    # the same name twice, road and vehicle changes applying from the next episode
    client.set_parameters('plant', {'duration': 1.0, 'real_time_factor': 0.0})
    for amplitude, sprung_mass in ((0.1, -1.0), (0.05, 400.0)):
        client.set_parameters('road', {'amplitude': amplitude})
        client.set_parameters('plant', {'sprung_mass': sprung_mass})
        result = client.run_episode('again', timeout_sec=60.0)
        assert result.outcome is Outcome.DONE
        road = result.positions[:, 2]
        np.testing.assert_array_equal(road, np.where(result.time >= 0.2 - 1e-12, amplitude, 0))
        car = dict(TABLE1, m1=TABLE1['m1'] if sprung_mass < 0 else sprung_mass)
        states, _ = closed_loop_trajectory(road, LQR_K, 'absolute', DT, **car)
        z1 = result.positions[:, 0]
        np.testing.assert_allclose(z1 / np.abs(states[:, 0]).max(),
                                   states[:, 0] / np.abs(states[:, 0]).max(), atol=1e-9)
    # and a plain pothole still matches after all that
    client.set_parameters('road', {'amplitude': 0.1})
    client.set_parameters('plant', {'sprung_mass': -1.0})
    assert_matches_exact_integration(client.run_episode(), LQR_K, 'absolute')


def test_a_paced_plant_answers_parameters_and_stops_while_a_step_waits(start_set, ros_node):
    """dt 0.05 s at a real-time factor of 0.01: every step waits 5 s of wall time. The wait is
    in the plant's spinner, not in a callback, so its services and stop requests are answered
    at once meanwhile (a sleeping callback would hold them for seconds)."""
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.0, 'dt': 0.05,
                                   'real_time_factor': 0.01})
    client = connect(ros_node)
    node, spinner = ros_node
    name = client.start_episode('slow')
    assert spinner.spin_until(lambda: client.states_received() >= 1, 20.0), 'state 0 is out'
    # answered well inside the 5 s that step 1 waits (a refusal or no answer raises SilError)
    client.set_parameters('plant', {'duration': 2.0}, timeout_sec=1.5)
    assert client.get_parameters('plant', ['duration'], 1.5) == {'duration': 2.0}
    assert client.states_received() == 1, 'still waiting for the wall time of step 1'
    client.stop_episode(name)
    assert spinner.spin_until(lambda: client.episode_finished(name) is not None, 2.0)
    assert client.episode_finished(name).outcome is Outcome.STOPPED
