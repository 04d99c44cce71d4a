"""The live view (``ros2 run qc_live live``) with a real Foxglove WebSocket protocol client.

The client (``tools/foxglove_client/client.mjs``) is third-party code: ``@foxglove/ws-protocol``
speaks the protocol and ``@foxglove/rosmsg2-serialization`` decodes each message from the schema
the channel advertises, as Foxglove does. What it decodes must equal what the plant published
(received here over DDS); a client that stops reading must not hold up the lock-step loop.
"""

import json
from pathlib import Path
import re
import shutil
import socket
import subprocess
import time

from ament_index_python.packages import get_package_share_directory
import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from support.episodes import LQR_K, POTHOLE, connect

from qc_client.processes import NodeProcess
from qc_client.sil_client import SilClient
from qc_common.episode import EpisodeFinished, EpisodeStarted, Outcome, parse_status
from qc_live import server
from qc_live.channels import channel_schema, live_topics
from qc_live.live_node import SERVING, STREAMING
from qc_plant.sinks import TAP_ATTACHED

ROOT = Path(__file__).resolve().parent.parent
CLIENT = ROOT / 'tools' / 'foxglove_client' / 'client.mjs'
EPISODE_TOPICS = ('/state', '/actuator_force', '/road_profile', '/episode_status')


def client_command():
    node = shutil.which('node')
    assert node, 'node (Node.js >= 18) is not installed: install it, then run ./setup.sh'
    assert (CLIENT.parent / 'node_modules' / '@foxglove' / 'ws-protocol').is_dir(), \
        'tools/foxglove_client has no node_modules: run ./setup.sh ' \
        '(npm ci --prefix tools/foxglove_client)'
    return [node, str(CLIENT)]


class ProtocolClient:
    """``client.mjs`` in its own process group; its JSON lines read from its stdout file."""

    def __init__(self, tmp_path, url, *args):
        name = f'client_{len(list(tmp_path.glob("client_*.jsonl")))}'
        self.stderr_path = tmp_path / f'{name}.err'
        with open(tmp_path / f'{name}.jsonl', 'w') as out, open(self.stderr_path, 'w') as err:
            process = subprocess.Popen([*client_command(), '--url', url, *args], stdout=out,
                                       stderr=err, stdin=subprocess.DEVNULL,
                                       start_new_session=True)
        self.process = NodeProcess(name, process, str(tmp_path / f'{name}.jsonl'))

    def lines(self) -> list:
        text = self.process.log()
        return [json.loads(line) for line in text[:text.rfind('\n') + 1].splitlines()]

    def messages(self, topic) -> list:
        return [line for line in self.lines() if line.get('topic') == topic]

    def subscribed(self) -> set:
        topics = set()
        for line in self.lines():
            topics.update(line.get('topics', []) if line.get('connected') else [])
            topics.update([line['subscribed']] if 'subscribed' in line else [])
        return topics

    def wait_until(self, done, what, timeout_sec, pause):
        deadline = time.monotonic() + timeout_sec
        while not done():
            assert self.process.process.poll() is None, \
                f'the client exited ({self.process.process.returncode}) before {what}: ' \
                f'{self.stderr_path.read_text()}'
            assert time.monotonic() < deadline, f'{what} not within {timeout_sec} s'
            pause(0.05)

    def stop(self):
        return self.process.stop()


@pytest.fixture
def start_client(tmp_path):
    """Start ``client.mjs`` with a URL and options; every client stopped after the test (before
    the nodes: this fixture comes after ``start_node`` in a test's arguments)."""
    started = []

    def start(url, *args):
        started.append(ProtocolClient(tmp_path, url, *args))
        return started[-1]

    yield start
    for client in started:
        client.stop()


def start_live(start_node, spinner, *ros_args):
    """The live node on a free port; returns (process, its ws:// URL)."""
    live = start_node('qc_live', 'live', ['--ros-args', '-p', 'port:=0', *ros_args])
    assert live.wait_for_output(SERVING, 30.0, spinner.spin_some), live.log()
    return live, re.search(r'ws://[\d.]+:\d+', live.log()).group(0)


def wait_streaming(live, sil_set, topics, spinner):
    """Until the live node serves ``topics`` from the tap and the plant says it feeds it."""
    for topic in topics:
        assert live.wait_for_output(f'{STREAMING} {topic}\n', 20.0, spinner.spin_some), live.log()
    plant = next(n for n in sil_set.nodes if n.name.endswith('plant'))
    assert plant.wait_for_output(TAP_ATTACHED, 20.0, spinner.spin_some), plant.log()


def statuses(client, topic='/episode_status') -> list:
    return [parse_status(m['message']['data']) for m in client.messages(topic)]


def finished(client, name, topic='/episode_status'):
    return any(isinstance(s, EpisodeFinished) and s.episode == name
               for s in statuses(client, topic))


def stamp_ns(message) -> int:
    stamp = message['header']['stamp']
    return stamp['sec'] * 1_000_000_000 + stamp['nanosec']


def test_a_protocol_client_decodes_what_the_plant_published(start_set, start_node, ros_node,
                                                           start_client):
    sil_set = start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.5},
                        controller={'gains': LQR_K})
    _, spinner = ros_node
    live, url = start_live(start_node, spinner)
    sil = connect(ros_node)
    viewer = start_client(url, '--topics', ','.join(EPISODE_TOPICS))
    viewer.wait_until(lambda: viewer.subscribed() >= set(EPISODE_TOPICS), 'subscribed', 20.0,
                      spinner.spin_some)
    wait_streaming(live, sil_set, EPISODE_TOPICS, spinner)

    result = sil.run_episode('live')
    assert result.outcome is Outcome.DONE
    sent = [deserialize_message(data, JointState) for data in sil.received_state_messages()]
    # the answer to the last state comes after the end report (the plant sends it on with
    # its next batch)
    viewer.wait_until(lambda: len(viewer.messages('/state')) >= len(sent)
                      and finished(viewer, 'live')
                      and len(viewer.messages('/actuator_force')) >= len(result.force),
                      'every state, force and the end report', 20.0, spinner.spin_some)

    states = viewer.messages('/state')
    assert len(states) == len(sent) == result.status.states
    for line, msg in zip(states, sent):
        got = line['message']
        assert got['header']['stamp'] == {'sec': msg.header.stamp.sec,
                                          'nanosec': msg.header.stamp.nanosec}
        assert got['header']['frame_id'] == msg.header.frame_id
        assert got['name'] == list(msg.name)
        assert got['position'] == list(msg.position)
        assert got['velocity'] == list(msg.velocity)
        assert got['effort'] == list(msg.effort)
    log_times = [line['logTime'] for line in states]
    assert log_times == sorted(log_times)
    assert abs(log_times[-1] - time.time_ns()) < 60e9, 'log time is the (wall) receive time'

    forces = {stamp_ns(m['message']): m['message'] for m in viewer.messages('/actuator_force')}
    for t, u in zip(result.time, result.force):
        assert forces[round(t * 1e9)]['name'] == ['actuator']
        assert forces[round(t * 1e9)]['effort'] == [u]
    road = {stamp_ns(m['message']): m['message']['position'] for m in
            viewer.messages('/road_profile')}
    assert all(road[round(t * 1e9)] == [zr] for t, zr in zip(result.time, result.positions[:, 2]))
    reports = [s for s in statuses(viewer) if s.episode == 'live']
    assert [type(s) for s in reports] == [EpisodeStarted, EpisodeFinished]
    assert reports[1].outcome is Outcome.DONE
    assert viewer.stop() == 0


def test_a_client_that_stops_reading_does_not_hold_up_the_loop(start_set, start_node, ros_node,
                                                               start_client):
    # a namespaced set: the live node finds its channels and its plant's tap under /car0
    sil_set = start_set('/car0', road=POTHOLE, plant={'autostart': False, 'duration': 5.0},
                        controller={'gains': LQR_K})
    node, spinner = ros_node
    live, url = start_live(start_node, spinner, '-p', 'namespace:=/car0')
    sil = SilClient(node, spinner, '/car0', collect=False)
    sil.wait_until_connected(timeout_sec=20.0)
    stalled = start_client(url, '--stall-after', '20')
    car0 = {f'/car0{topic}' for topic in EPISODE_TOPICS}
    stalled.wait_until(lambda: stalled.subscribed() >= car0, 'subscribed', 20.0,
                       spinner.spin_some)
    wait_streaming(live, sil_set, sorted(car0), spinner)

    result = sil.run_episode('with_a_stalled_viewer', timeout_sec=60.0)
    assert result.outcome is Outcome.DONE
    assert result.status.steps == 5000
    assert len([line for line in stalled.lines() if 'topic' in line]) == 20
    assert stalled.process.process.poll() is None, 'the stalled client stays connected'

    reader = start_client(url, '--topics', '/car0/state,/car0/episode_status')
    reader.wait_until(lambda: reader.subscribed() >= {'/car0/state', '/car0/episode_status'},
                      'subscribed', 20.0, spinner.spin_some)
    sil.run_episode('after', timeout_sec=60.0)
    reader.wait_until(lambda: finished(reader, 'after', '/car0/episode_status'),
                      'the next episode reported', 20.0, spinner.spin_some)
    assert reader.messages('/car0/state'), 'the live node still serves a reading client'


def layout_strings(value):
    if isinstance(value, dict):
        for key, item in value.items():
            yield key
            yield from layout_strings(item)
    elif isinstance(value, list):
        for item in value:
            yield from layout_strings(item)
    elif isinstance(value, str):
        yield value


def test_the_layout_names_the_topics_the_set_publishes():
    path = Path(get_package_share_directory('qc_live')) / 'quarter_car.json'
    layout = json.loads(path.read_text())
    assert {'configById', 'layout'} <= set(layout)
    text = '\n'.join(layout_strings(layout))
    for path_expression in ('/state.position[0]', '/state.position[1]', '/state.position[2]',
                            '/actuator_force.effort[0]', '/studio_script/travel'):
        assert path_expression in text
    assert any(c.get('topicPath') == '/episode_status' for c in layout['configById'].values())
    script = next(iter(layout['userNodes'].values()))['sourceCode']
    assert '"/state"' in script and 'position[0] - position[1]' in script
    # every panel the layout arranges is configured, and every configured one is shown
    shown = set(re.findall(r'"(\w+![\w-]+)"', json.dumps(layout['layout'])))
    assert shown == set(layout['configById'])


def run_live(env, name, value):
    return subprocess.run(['ros2', 'run', 'qc_live', 'live', '--ros-args', '-p',
                           f'{name}:={value}'], env=env, capture_output=True, text=True,
                          timeout=60)


def assert_one_line_exit_2(result, named):
    lines = (result.stdout + result.stderr).strip().splitlines()
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert len(lines) == 1 and lines[0].startswith('live: error:'), lines
    assert named in lines[0], lines


def test_bad_ports_and_addresses_exit_2_with_one_line(ros_env):
    for name, value, named in (('port', '70000', '70000'), ('port', '-1', '-1'),
                               ('port', 'x', "'x'"), ('address', '192.0.2.1', "'192.0.2.1'"),
                               ('namespace', '/car0/3x', "'/car0/3x'")):
        assert_one_line_exit_2(run_live(ros_env, name, value), named)
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert_one_line_exit_2(run_live(ros_env, 'port', port), f'port {port} on 127.0.0.1 is '
                                                                 'in use')


def test_channels_are_the_fully_qualified_topics_with_their_ros2msg_schema():
    names = {t.name: t.type_name for t in live_topics('car0/')}
    assert names['/car0/state'] == 'sensor_msgs/msg/JointState'
    assert names['/car0/episode_status'] == 'std_msgs/msg/String'
    assert {t.name for t in live_topics('')} == {
        '/state', '/actuator_force', '/road_profile', '/episode_status', '/sensors',
        '/state_estimate', '/actuator_applied'}
    schema = channel_schema('sensor_msgs/msg/JointState')
    assert (schema.name, schema.encoding) == ('sensor_msgs/msg/JointState', 'ros2msg')
    text = schema.data.decode()
    assert 'float64[] position' in text and '\nMSG: std_msgs/Header\n' in text
    assert '\nMSG: builtin_interfaces/Time\n' in text


def test_the_server_names_a_port_in_use_and_its_url():
    first = server.start('127.0.0.1', 0, 'test')
    try:
        assert first.port > 0
        try:
            server.start('127.0.0.1', first.port, 'test')
        except ValueError as exc:
            assert f'port {first.port} on 127.0.0.1 is in use' in str(exc)
        else:
            raise AssertionError('a second server on the same port started')
    finally:
        first.stop()
    assert server.url('::1', 8765) == 'ws://[::1]:8765'
