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


WAITING = 'Waiting for at least {} matching subscription(s)...'


def ros2cli_waiting_lines(max_wait):
    """How many "Waiting ..." lines ros2topic/verb/pub.py prints before it times out: its loop,
    run on its own counters (a look every 0.1 s, the line every tenth look, the time waited the
    sum of its 0.1 s sleeps), so the count does not depend on how fast the machine is."""
    times_since_last_log, total_wait_time, lines = 0, 0, 0
    while True:
        if not times_since_last_log:
            lines += 1
        if max_wait <= total_wait_time:
            return lines
        times_since_last_log = (times_since_last_log + 1) % 10
        total_wait_time += 0.1


def test_pub_says_it_waits_only_while_subscriptions_are_missing(ros_env, demo):
    # ros2topic/verb/pub.py (ros2cli 0.32) makes its publisher after ros2cli/node/direct.py's
    # discovery spin (--spin-time, 0.5 s): a subscription found meanwhile matches it at once,
    # and its first look at the matched count, before any line, finds it. 6 s covers the demo's
    # own start and two of Fast DDS's 3 s announcement periods (on this 2-core machine under
    # load, discovery took 0.01 to 2.2 s: at 0.5 s both tools print the line now and then).
    lines = ok(ros2(ros_env, 'topic', 'pub', '--once', '--spin-time', '6', '/command',
                    'std_msgs/msg/String', '{data: hi}')).splitlines()
    assert lines[0] == 'publisher: beginning loop', lines

    # No wait asked for: no line, whatever has been discovered.
    lines = ok(ros2(ros_env, 'topic', 'pub', '-t', '1', '-w', '0', '--keep-alive', '0.01',
                    '--spin-time', '0', '/command', 'std_msgs/msg/String')).splitlines()
    assert lines[0] == 'publisher: beginning loop', lines


@pytest.mark.parametrize('max_wait', ['1.0', '2.0'])
def test_pub_waiting_for_too_few_subscriptions_prints_as_ros2cli(ros_env, demo, max_wait):
    # Only the demo subscribes: 2 never match. The line at the first look and every tenth,
    # ros2cli's count of them (1.0 s: 2, as ten sums of 0.1 fall short of 1.0; 2.0 s: 3),
    # then the error in ros2topic/verb/pub.py's words (its "subcribers" too), status 1.
    result = ros2(ros_env, 'topic', 'pub', '-w', '2', '--max-wait-time-secs', max_wait,
                  '/command', 'std_msgs/msg/String')
    assert result.returncode == 1, result
    assert result.stdout.splitlines() == \
        [WAITING.format(2)] * ros2cli_waiting_lines(float(max_wait))
    assert re.fullmatch(r'Timed out waiting for subscribers: Expected 2 subcribers but only got '
                        r'[01] subscribers\n', result.stderr), result.stderr


def test_pub_has_the_direct_nodes_options_not_the_daemons(ros_env):
    # ros2topic's pub adds ros2cli/node/direct.py's --spin-time and -s, never --no-daemon
    result = ros2(ros_env, 'topic', 'pub', '--no-daemon', '/x', 'std_msgs/msg/String')
    assert result.returncode == 2, result
    assert result.stderr.splitlines()[-1] == 'ros2: error: unrecognized arguments: --no-daemon'
    usage = ok(ros2(ros_env, 'topic', 'pub', '--help'))
    assert re.search(r'\[--spin-time SPIN_TIME\]\s+\[-s\]\s+topic_name', usage), usage


def info_once_seen(env, topic, flag, seen):
    """``ros2 topic info TOPIC FLAG``'s output once it shows ``seen``: the tool's node
    discovers the demo anew each run."""
    def info():
        out = ok(ros2(env, 'topic', 'info', topic, flag))
        return out if seen in out else None
    return poll(info)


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

    published = info_once_seen(ros_env, '/state', '-v', 'Publisher count: 1')
    assert re.fullmatch('Type: sensor_msgs/msg/JointState\n\nPublisher count: 1\n\n'
                        + endpoint('PUBLISHER', 'sensor_msgs/msg/JointState')
                        + 'Subscription count: 0\n\n', published), published
    subscribed = info_once_seen(ros_env, '/command', '--verbose', 'Subscription count: 1')
    assert re.fullmatch('Type: std_msgs/msg/String\n\nPublisher count: 0\n\n'
                        'Subscription count: 1\n\n'
                        + endpoint('SUBSCRIPTION', 'std_msgs/msg/String'), subscribed), subscribed
