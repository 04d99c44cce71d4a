"""``ros2 topic echo|hz|pub|info`` of the stand-in at the edges where ros2cli 0.32 (Jazzy) has
its own words and exit statuses.

Each test runs ``.venv/bin/ros2`` against the demo node (tests/support/ros2cli_demo_node.py) in
a domain of its own; helpers and domains come from tests/support/ros2cli.py.
"""

import re
import signal

import pytest
from support.ros2cli import (
    ROS2,
    needs_stand_in,
    ok,
    poll,
    ros2,
    ros2cli_env,
    spawn,
    start_demo,
    stop,
)

pytestmark = needs_stand_in


@pytest.fixture
def ros_env(tmp_path):
    return ros2cli_env(tmp_path)


@pytest.fixture
def demo(ros_env, tmp_path):
    proc = start_demo(ros_env, tmp_path)
    yield proc
    stop(proc)


def test_echo_of_an_unknown_topic_warns_then_fails(ros_env, demo):
    # The README's `ros2 topic echo /episode_status` before the plant is up.
    # ros2topic/api (get_msg_class): the warning, on stdout; ros2topic/verb/echo.py: the error,
    # a RuntimeError that ros2cli/cli.py returns as a string (stderr, status 1).
    result = ros2(ros_env, 'topic', 'echo', '/episode_status', '--spin-time', '1')
    assert result.returncode == 1, result
    assert result.stdout == 'WARNING: topic [/episode_status] does not appear to be published yet\n'
    assert result.stderr == 'Could not determine the type for the passed topic\n'


def test_interrupted_echo_and_hz_exit_as_ros2cli(ros_env, demo, tmp_path):
    # ros2cli/cli.py: KeyboardInterrupt (SIGINT) -> signal.SIGINT (2), rclpy's
    # ExternalShutdownException (SIGTERM) -> signal.SIGTERM (15); no traceback either way.
    # hz of a topic nobody publishes warns (ros2topic/api get_msg_class) and waits for it.
    logs = {name: tmp_path / f'{name}.log' for name in ('echo', 'hz', 'hz_unknown', 'echo_term')}
    procs = {
        'echo': spawn([ROS2, 'topic', 'echo', '/state', '--field', 'name'], ros_env,
                      logs['echo']),
        'hz': spawn([ROS2, 'topic', 'hz', '/state'], ros_env, logs['hz']),
        'hz_unknown': spawn([ROS2, 'topic', 'hz', '/episode_status', '--spin-time', '0.5'],
                            ros_env, logs['hz_unknown']),
        'echo_term': spawn([ROS2, 'topic', 'echo', '/state', '--field', 'name'], ros_env,
                           logs['echo_term']),
    }
    try:
        poll(lambda: all((logs[name].read_text().count('---\n') >= 2
                          for name in ('echo', 'echo_term'))))
        poll(lambda: 'average rate: ' in logs['hz'].read_text())
        poll(lambda: logs['hz_unknown'].read_text() ==
             'WARNING: topic [/episode_status] does not appear to be published yet\n')
        procs['echo_term'].send_signal(signal.SIGTERM)
        assert procs['echo_term'].wait(10) == 15
    finally:
        codes = {name: stop(proc) for name, proc in procs.items()}
    assert codes == {'echo': 2, 'hz': 2, 'hz_unknown': 2, 'echo_term': 15}
    for log in logs.values():
        assert 'Traceback' not in log.read_text()


def test_pub_says_it_waits_while_subscriptions_are_missing(ros_env, demo):
    # ros2topic/verb/pub.py: the line on stdout at once and each second while fewer than the
    # wanted subscriptions match (1 with --once), none when no wait is asked for. A
    # subscription discovered before the first look is waited for by no line at all.
    waiting = 'Waiting for at least {} matching subscription(s)...'
    lines = ok(ros2(ros_env, 'topic', 'pub', '--once', '/command', 'std_msgs/msg/String',
                    '{data: hi}')).splitlines()
    start = lines.index('publisher: beginning loop')
    assert set(lines[:start]) <= {waiting.format(1)}, lines

    lines = ok(ros2(ros_env, 'topic', 'pub', '-t', '1', '-w', '0', '--keep-alive', '0.01',
                    '/command', 'std_msgs/msg/String')).splitlines()
    assert lines[0] == 'publisher: beginning loop', lines

    # Only the demo subscribes: 2 never match. Lines at 0 s and 1 s, the error at 1.5 s, in
    # ros2topic/verb/pub.py's words (its "subcribers" too), status 1.
    result = ros2(ros_env, 'topic', 'pub', '-w', '2', '--max-wait-time-secs', '1.5', '/command',
                  'std_msgs/msg/String')
    assert result.returncode == 1, result
    assert result.stdout.splitlines() == [waiting.format(2)] * 2
    assert re.fullmatch(r'Timed out waiting for subscribers: Expected 2 subcribers but only got '
                        r'[01] subscribers\n', result.stderr), result.stderr


def test_topic_info_verbose_lists_every_endpoint(ros_env, demo):
    # ros2topic/verb/info.py: with -v every line ends in a blank one and each endpoint is
    # printed as rclpy's TopicEndpointInfo.__str__ lays it out.
    def endpoint(kind, msg_type):
        return (rf'Node name: demo\nNode namespace: /\nTopic type: {msg_type}\n'
                r'Topic type hash: RIHS01_[0-9a-f]{64}\n'
                rf'Endpoint type: {kind}\nGID: [0-9a-f]{{2}}(\.[0-9a-f]{{2}}){{15}}\n'
                r'QoS profile:\n  Reliability: RELIABLE\n  History \(Depth\): \w+( \(\d+\))?\n'
                r'  Durability: VOLATILE\n  Lifespan: Infinite\n  Deadline: Infinite\n'
                r'  Liveliness: AUTOMATIC\n  Liveliness lease duration: Infinite\n\n')

    published = ok(ros2(ros_env, 'topic', 'info', '/state', '-v'))
    assert re.fullmatch('Type: sensor_msgs/msg/JointState\n\nPublisher count: 1\n\n'
                        + endpoint('PUBLISHER', 'sensor_msgs/msg/JointState')
                        + 'Subscription count: 0\n\n', published), published
    subscribed = ok(ros2(ros_env, 'topic', 'info', '/command', '--verbose'))
    assert re.fullmatch('Type: std_msgs/msg/String\n\nPublisher count: 0\n\n'
                        'Subscription count: 1\n\n'
                        + endpoint('SUBSCRIPTION', 'std_msgs/msg/String'), subscribed), subscribed
