"""The recorder (``ros2 run qc_bag record``) on a real road + plant + controller run.

Its bags are checked with readers that share no code with it: ``rosbags`` (as a rosbag2 directory
and as a bare ``.mcap``, types built from the schema stored in the bag) and ``mcap_ros2``'s
decoder; a recorder killed with SIGKILL leaves an ``.mcap`` readable by the ``mcap`` library's
non-seeking reader up to its last chunk.
"""

import os
import signal
import time

import numpy as np
import pytest
from support.bags import (
    DATA_TOPICS,
    JOINT_STATE,
    load_metadata,
    wait_recorder_subscribed,
    wait_until_recorded,
)
from support.episodes import DT, LQR_K, POTHOLE
import yaml

from qc_client.sil_client import SilClient


def read_with_rosbags(path):
    """{topic: [(log_time, decoded message)]} and the connections, with rosbags' own decoder and
    types built from the message definitions stored in the bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typestore = get_typestore(Stores.EMPTY)
    out = {}
    with Reader(path) as reader:
        for conn in reader.connections:
            assert conn.msgdef.data, f'{conn.topic}: no message definition in the bag'
            typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, timestamp, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append((timestamp, msg))
        info = {'connections': list(reader.connections), 'start_time': reader.start_time,
                'end_time': reader.end_time, 'duration': reader.duration,
                'message_count': reader.message_count}
    return out, info


def read_with_mcap_ros2(path):
    """{topic: [(log_time, decoded message, schema name)]} from mcap_ros2's decoder."""
    from mcap_ros2.reader import read_ros2_messages

    out = {}
    for m in read_ros2_messages(str(path)):
        out.setdefault(m.channel.topic, []).append((m.log_time_ns, m.ros_msg, m.schema.name))
    return out


def test_recorded_episode_opens_in_independent_readers(start_set, start_node, ros_node,
                                                       tmp_path):
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 1.5, 'dt': DT},
              controller={'gains': LQR_K})
    bag = tmp_path / 'bag'
    recorder = start_node('qc_bag', 'record', [*DATA_TOPICS, '/clock', 'episode_status',
                                                   '-o', str(bag), '--custom-data', 'run=test'])
    node, spinner = ros_node
    client = SilClient(node, spinner)
    client.wait_until_connected(timeout_sec=20.0)
    wait_recorder_subscribed(spinner, node, DATA_TOPICS + ('/clock', '/episode_status'),
                             recorder)
    result = client.run_episode(timeout_sec=60.0)
    received_states = client.received_state_messages()
    assert len(received_states) == result.status.states == len(result.time) > 1000
    publishers = {t: node.get_publishers_info_by_topic(t) for t in DATA_TOPICS}
    wait_until_recorded(spinner, bag, '/state', len(received_states))
    assert recorder.stop() == 0, recorder.log()
    assert 'wrote' in recorder.log()

    meta = load_metadata(bag)
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['ros_distro'] == 'jazzy'
    assert meta['compression_format'] == '' and meta['compression_mode'] == ''
    mcap_name = meta['relative_file_paths'][0]
    assert meta['relative_file_paths'] == [mcap_name] == [f['path'] for f in meta['files']]
    mcap_path = bag / mcap_name
    assert mcap_path.is_file()
    assert meta['custom_data']['run'] == 'test'
    assert 'record' in meta['custom_data']['qc.record.command_line']
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert set(DATA_TOPICS) <= set(topics)
    for name in DATA_TOPICS:
        tm = topics[name]['topic_metadata']
        assert tm['type'] == JOINT_STATE and tm['serialization_format'] == 'cdr'
        # the hash the publisher itself announces on the graph
        assert tm['type_description_hash'] == str(publishers[name][0].topic_type_hash)
        assert tm['type_description_hash'].startswith('RIHS01_')
        assert isinstance(tm['offered_qos_profiles'], str)
        qos = yaml.safe_load(tm['offered_qos_profiles'])
        assert len(qos) == 1 and qos[0]['reliability'] == 'reliable'
        assert qos[0]['durability'] == 'transient_local'  # late readers get the history
    assert topics['/state']['message_count'] == len(received_states)
    assert sum(t['message_count'] for t in topics.values()) == meta['message_count']
    start = meta['starting_time']['nanoseconds_since_epoch']
    duration = meta['duration']['nanoseconds']
    assert meta['files'][0]['message_count'] == meta['message_count']
    assert meta['files'][0]['starting_time']['nanoseconds_since_epoch'] == start

    by_reader = {}
    for path in (bag, mcap_path):  # rosbag2 directory, then bare .mcap
        messages, info = read_with_rosbags(path)
        by_reader[str(path)] = messages
        assert info['message_count'] == meta['message_count']
        assert info['start_time'] == start and info['duration'] == duration + 1
        conns = {c.topic: c for c in info['connections']}
        assert set(conns) == set(topics)
        for name, topic in topics.items():
            assert conns[name].msgtype == topic['topic_metadata']['type']
            assert conns[name].msgcount == topic['message_count'] == len(messages.get(name, []))
        times = [t for msgs in messages.values() for t, _ in msgs]
        assert min(times) == start and max(times) == start + duration
    mcap_messages = read_with_mcap_ros2(mcap_path)
    assert {t: len(m) for t, m in mcap_messages.items()} == {
        t: topic['message_count'] for t, topic in topics.items() if topic['message_count']}
    for name in DATA_TOPICS:
        assert {schema for _, _, schema in mcap_messages[name]} == {JOINT_STATE}
    times = [t for msgs in mcap_messages.values() for t, _, _ in msgs]
    assert min(times) == start and max(times) == start + duration

    # the recorded states are the ones the client received, in order, value for value
    for states in (by_reader[str(bag)]['/state'], by_reader[str(mcap_path)]['/state'],
                   [(t, m) for t, m, _ in mcap_messages['/state']]):
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                           for _, m in states])
        np.testing.assert_array_equal(stamps, np.round(result.time / DT).astype(int) * 10**6)
        np.testing.assert_array_equal(np.array([list(m.position) for _, m in states]),
                                      result.positions)
        np.testing.assert_array_equal(np.array([list(m.velocity) for _, m in states]),
                                      result.velocities)
        assert [list(m.name) for _, m in states[:1]] == [['sprung_mass', 'unsprung_mass',
                                                          'road']]
    forces = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.effort[0]
              for _, m, _ in mcap_messages['/actuator_force']}
    np.testing.assert_array_equal(
        [forces[int(round(t / DT)) * 10**6] for t in result.time[:-1]], result.force[:-1])
    # raw bytes are written unchanged
    from mcap.reader import make_reader
    with open(mcap_path, 'rb') as f:
        raw_states = [m.data for _, _, m in make_reader(f).iter_messages(topics=['/state'])]
    assert raw_states == received_states
    assert any('"finished"' in m.data for _, m, _ in mcap_messages.get('/episode_status', []))


def test_sigkilled_recorder_leaves_a_readable_file(start_set, start_node, ros_node, tmp_path):
    from mcap.reader import NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory

    # paced and running until stopped: the recorder is killed mid-run
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.0, 'dt': DT,
                                   'real_time_factor': 1.0}, controller={'gains': LQR_K})
    bag = tmp_path / 'killed'
    recorder = start_node('qc_bag', 'record', [*DATA_TOPICS, '-o', str(bag)])
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    wait_recorder_subscribed(spinner, node, DATA_TOPICS, recorder)
    client.start_episode()
    wait_until_recorded(spinner, bag, '/state', 1500)
    killed_at = time.time_ns()
    os.killpg(recorder.process.pid, signal.SIGKILL)
    recorder.process.wait(timeout=10)
    assert recorder.process.returncode == -signal.SIGKILL
    client.stop_episode()
    assert not (bag / 'metadata.yaml').exists()
    mcap_files = list(bag.glob('*.mcap'))
    assert len(mcap_files) == 1

    decoded = {}
    last_time = 0
    with open(mcap_files[0], 'rb') as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, msg in reader.iter_decoded_messages(
                    log_time_order=False):
                assert schema.name == JOINT_STATE and schema.encoding == 'ros2msg'
                assert channel.message_encoding == 'cdr'
                decoded.setdefault(channel.topic, []).append(msg)
                last_time = max(last_time, message.log_time)
        except Exception as exc:  # noqa: BLE001 - a torn last record ends the readable part
            print(f'stream ended with {type(exc).__name__}: {exc}')
    assert set(decoded) == set(DATA_TOPICS)
    states = decoded['/state']
    assert len(states) > 1000, 'more than a second of the 3 s run was recorded'
    assert killed_at - last_time < 1.0e9, (
        f'the file ends {(killed_at - last_time) / 1e9:.2f} s before the kill')
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in states])
    assert stamps[0] == 0
    # the plant sends state 0 again until it is answered (discovery can be slow): from the last
    # of those on, every step, in order, none lost
    resent = np.flatnonzero(stamps == 0)
    np.testing.assert_array_equal(resent, np.arange(len(resent)))
    np.testing.assert_array_equal(np.diff(stamps[resent[-1]:]), 10**6)


@pytest.mark.parametrize('args, message', [
    ([], 'no topics given'),
    (['state', '-a'], 'not both'),
    (['--bogus', 'state'], 'unrecognized arguments'),
    (['bad name!'], 'invalid topic name'),
])
def test_bad_arguments_exit_2_with_one_line(ros_env, tmp_path, args, message):
    import subprocess

    out = tmp_path / 'never'
    proc = subprocess.run(['ros2', 'bag', 'record', *args, '-o', str(out)], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr, proc.stderr
    assert not out.exists()


def test_existing_output_folder_is_refused(ros_env, tmp_path):
    import subprocess

    (tmp_path / 'exists').mkdir()
    proc = subprocess.run(['ros2', 'bag', 'record', 'state', '-o', str(tmp_path / 'exists')],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'already exists' in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not any((tmp_path / 'exists').iterdir())
