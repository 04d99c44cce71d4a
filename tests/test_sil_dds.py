"""The road, plant and controller executables over DDS, as a user runs them (``ros2 run``)."""

import numpy as np
import pytest
from std_msgs.msg import String
from support.episodes import DT, LQR_K, POTHOLE, assert_matches_exact_integration, connect, ros2

from qc_client.sil_client import SilError
from qc_common import topics
from qc_common.cdr import JointStateLayout, decode_joint_state
from qc_common.episode import Outcome
from qc_common.qos import EPISODE_QOS, STREAM_QOS


def test_pothole_episodes_equal_exact_integration(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 1.5, 'dt': DT})
    client = connect(ros_node)
    for gains, convention in (([0.0] * 4, 'absolute'), (LQR_K, 'absolute'),
                              (LQR_K, 'deflection'), ([0.0] * 4, 'deflection')):
        client.set_parameters('controller', {'gains': gains, 'state_convention': convention})
        result = client.run_episode(timeout_sec=60.0)
        assert_matches_exact_integration(result, gains, convention)


def test_lqr_design_parameters_set_the_gains(start_set, ros_node):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.5},
              controller={'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4})
    client = connect(ros_node)
    gains = client.get_parameters('controller', ['gains'])['gains']
    np.testing.assert_allclose(gains, [291.6, 2918.8, -21633.0, -1884.8], rtol=2e-4)
    # a redesign in the other convention updates gains in the same request
    client.set_parameters('controller', {'state_convention': 'deflection'})
    deflection_gains = client.get_parameters('controller', ['gains'])['gains']
    assert not np.allclose(deflection_gains, gains)
    result = client.run_episode(timeout_sec=60.0)
    assert_matches_exact_integration(result, deflection_gains, 'deflection')
    with pytest.raises(SilError, match='lqr_q_diag'):
        client.set_parameters('controller', {'lqr_q_diag': [1.0, -1.0, 1.0, 1.0]})


def test_gains_changed_mid_run_and_bad_values_refused(start_set, ros_node, ros_env):
    k0, k1 = [100.0, 1000.0, -100.0, -50.0], LQR_K
    # paced, and running until stopped, so the ros2 commands below all land mid-run
    nodes = start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.0,
                                           'real_time_factor': 1.0},
                      controller={'gains': k0})
    client = connect(ros_node)
    name = client.start_episode()
    node, spinner = ros_node
    assert spinner.spin_until(lambda: client.states_received() > 500, 10.0)
    for bad, why in (('[.nan, 0.0, 0.0, 0.0]', 'non-finite'), ('[1.0, 2.0, 3.0]', '3 elements'),
                     ('abc', 'type'), ('[1.0, 2.0, .inf, 4.0]', 'non-finite')):
        code, out = ros2(ros_env, spinner, 'param', 'set', '/controller', 'gains', bad)
        assert 'parameter failed' in out and why in out, out
    for name_, bad in (('lqr_q_diag', 'abc'), ('lqr_q_diag', 'true'), ('lqr_r', 'abc')):
        code, out = ros2(ros_env, spinner, 'param', 'set', '/controller', name_, bad)
        assert 'parameter failed' in out, out
    code, out = ros2(ros_env, spinner, 'param', 'set', '/controller', 'gains', str(k1))
    assert code == 0 and 'Set parameter successful' in out, out
    changed_at = client.states_received()
    assert spinner.spin_until(lambda: client.states_received() > changed_at + 300, 10.0), \
        'some steps with the new gains'
    assert client.episode_finished(name) is None, 'the episode is still running'
    client.stop_episode(name)
    result = client.wait_for_episode(name, timeout_sec=30.0)
    assert result.outcome is Outcome.STOPPED and not nodes.exited()
    x = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                         result.positions[:, 1], result.velocities[:, 1]])
    done = ~np.isnan(result.force)
    with_k0 = np.isclose(result.force, -x @ k0, rtol=1e-9, atol=1e-9)
    with_k1 = np.isclose(result.force, -x @ np.array(k1), rtol=1e-9, atol=1e-9)
    assert (with_k0 | with_k1)[done].all(), 'every force is -K x for the old or the new gains'
    switch = np.argmax(with_k1 & ~with_k0)
    assert switch > 500 and with_k0[:switch].all() and with_k1[switch:][done[switch:]].all()
    code, out = ros2(ros_env, spinner, 'param', 'get', '/controller', 'gains')
    assert code == 0 and str(k1[0]) in out, out


def test_malformed_forces_never_enter_the_state(start_node, ros_node, ros_env):
    """The test plays the controller: before each good force it sends malformed ones."""
    start_node('qc_road', 'road', ['--ros-args', *sum(
        (['-p', f'{k}:={v}'] for k, v in POTHOLE.items()), [])])
    plant = start_node('qc_plant', 'plant',
                       ['--ros-args', '-p', 'autostart:=false', '-p', 'duration:=0.5'])
    node, spinner = ros_node
    gains = np.array(LQR_K)
    good = topics.actuator_layout()
    wrong_name = JointStateLayout(['motor'], position=False, velocity=False, effort=True)
    two = JointStateLayout(['actuator', 'extra'], position=False, velocity=False, effort=True)
    force_pub = node.create_publisher(topics.JOINT_STATE_TYPE, topics.ACTUATOR_FORCE,
                                      STREAM_QOS)
    states = []

    def play_controller(data):
        msg = decode_joint_state(data)
        states.append(msg)
        x = np.array([msg.position[0], msg.velocity[0], msg.position[1], msg.velocity[1]])
        stamp = msg.stamp_ns
        force_pub.publish(good.encode(stamp, effort=(float('nan'),)))
        force_pub.publish(wrong_name.encode(stamp, effort=(1e5,)))
        force_pub.publish(two.encode(stamp, effort=(1e5, 1e5)))
        force_pub.publish(b'\x00\x01\x00\x00garbage')
        force_pub.publish(good.encode(stamp + 7, effort=(1e5,)))  # stale stamp
        force_pub.publish(good.encode(stamp, effort=(-float(gains @ x),)))

    node.create_subscription(topics.JOINT_STATE_TYPE, topics.STATE, play_controller,
                             STREAM_QOS, callback_group=spinner.hot_group, raw=True)
    statuses = []
    node.create_subscription(String, topics.EPISODE_STATUS, lambda m: statuses.append(m.data),
                             EPISODE_QOS)
    start_pub = node.create_publisher(String, topics.START_EPISODE, EPISODE_QOS)
    assert spinner.spin_until(lambda: force_pub.get_subscription_count() >= 1
                              and start_pub.get_subscription_count() >= 1, 20.0)
    start_pub.publish(String(data='fuzzed'))
    assert spinner.spin_until(lambda: any('"finished"' in s for s in statuses), 60.0)
    assert '"done"' in statuses[-1]
    spinner.spin_until(lambda: len(states) >= 501, 5.0)
    assert len(states) == 501

    class Result:
        outcome = Outcome.DONE
        status = type('S', (), {'steps': 500})
        time = np.array([m.stamp_ns * 1e-9 for m in states])
        positions = np.array([m.position for m in states])
        velocities = np.array([m.velocity for m in states])
        force = None
    Result.force = -np.column_stack([Result.positions[:, 0], Result.velocities[:, 0],
                                     Result.positions[:, 1], Result.velocities[:, 1]]) @ gains
    assert np.isfinite(Result.positions).all() and np.isfinite(Result.velocities).all()
    assert_matches_exact_integration(Result, gains, 'absolute')
    assert plant.process.poll() is None
    assert 'dropped' in plant.log()


def test_two_namespaced_sets_run_side_by_side(start_set, ros_node):
    gains = {'/car0': [0.0] * 4, '/car1': LQR_K}
    for namespace, k in gains.items():
        start_set(namespace, road=POTHOLE, plant={'autostart': False, 'duration': 1.0},
                  controller={'gains': k})
    clients = {ns: connect(ros_node, ns) for ns in gains}
    names = {ns: client.start_episode() for ns, client in clients.items()}
    for ns, client in clients.items():
        assert_matches_exact_integration(client.wait_for_episode(names[ns], 60.0),
                                         gains[ns], 'absolute')
