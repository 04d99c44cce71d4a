"""``ros2 run qc_bag reindex`` (``ros2 bag reindex``) on bags whose recorder was SIGKILLed.

One run of road + plant + controller in which the plant records its own bag (``record_bag``)
and ``ros2 run qc_bag record`` records too; both recorders are SIGKILLed mid-episode. Their bags
have no metadata.yaml and their files no summary or footer: rosbags and mcap's indexed reader
refuse them. After ``reindex`` both open them, with every complete message of the file (read
before with mcap's stream reader, which needs no index), bytes and times unchanged, and
metadata.yaml's counts match. A healthy bag is left as it is; what is not a bag, or a bag still
being written, is refused with one line and exit 2, and nothing is changed.
"""

import hashlib
import os
import shutil
import signal
import struct
import subprocess
import time

from mcap.exceptions import McapError
import pytest
from rosbags.rosbag2 import ReaderError
from support.bags import load_metadata, read_bag
from support.environment import isolated_env
from support.episodes import DT, LQR_K, POTHOLE
from support.refusals import assert_one_line_refusal
from support.ros2cli import needs_stand_in, ros2

from qc_client.processes import SetProcesses, start_node

TOPICS = ('/road_profile', '/state', '/actuator_force')
RECORDED_STATES = 800  # on disk in each bag before the kill (0.8 s of the paced episode)
TIMEOUT = 60.0
START_TIMEOUT = 90.0  # start-up and 0.8 s of episode, on a loaded 2-core machine


def complete_messages(path):
    """``[(topic, log time, publish time, sequence, bytes)]`` of every complete message of an
    MCAP file, in the file's order, read with mcap's stream reader (no index needed; a torn last
    record ends it), and ``{topic: (schema name, encoding, text, channel metadata)}``."""
    from mcap.reader import NonSeekingReader

    messages, topics = [], {}
    with open(path, 'rb') as f:
        try:
            for schema, channel, message in NonSeekingReader(f).iter_messages(
                    log_time_order=False):
                messages.append((channel.topic, message.log_time, message.publish_time,
                                 message.sequence, message.data))
                topics[channel.topic] = (schema.name, schema.encoding, schema.data,
                                         channel.metadata)
        except Exception:  # noqa: BLE001 - the torn last record ends the readable part
            pass
    return messages, topics


def indexed_messages(path):
    """The same list and mapping read with mcap's indexed reader, and its summary."""
    from mcap.reader import make_reader

    messages, topics = [], {}
    with open(path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            messages.append((channel.topic, message.log_time, message.publish_time,
                             message.sequence, message.data))
            topics[channel.topic] = (schema.name, schema.encoding, schema.data,
                                     channel.metadata)
    return messages, topics, summary


def state_count(path):
    """The complete ``/state`` messages in ``path``, 0 until every topic of TOPICS has one (a
    recorder that matched a publisher late has it only later)."""
    topics = [topic for topic, *_ in complete_messages(path)[0]]
    return topics.count('/state') if set(TOPICS) <= set(topics) else 0


def digest(folder):
    """{name: sha256} of the files of a folder (what a refusal must leave as it was)."""
    return {name: hashlib.sha256((folder / name).read_bytes()).hexdigest()
            if (folder / name).is_file() else 'not a file' for name in os.listdir(folder)}


@pytest.fixture(scope='module')
def killed_bags(tmp_path_factory):
    """{'plant': bag, 'record': bag}: two bags of one episode whose recorders were SIGKILLed
    (copy one before changing it)."""
    root = tmp_path_factory.mktemp('killed')
    env = isolated_env(root / 'ros_log')
    bags = {'plant': root / 'plant_bag', 'record': root / 'record_bag'}
    # paced and running until stopped: the recorders are killed mid-episode
    sil_set = SetProcesses(road=POTHOLE, plant={'duration': 0.0, 'dt': DT,
                                                'real_time_factor': 1.0,
                                                'record_bag': str(bags['plant'])},
                           controller={'gains': LQR_K}, log_dir=str(root), env=env)
    recorder = start_node('qc_bag', 'record', [*TOPICS, '-o', str(bags['record'])],
                          str(root / 'record.log'), env)
    try:
        files = {kind: bag / f'{bag.name}_0.mcap' for kind, bag in bags.items()}
        deadline = time.monotonic() + START_TIMEOUT
        # the plant starts its episode once it sees road and controller on the graph; the
        # files show when each recorder has ended chunks holding enough of it
        while not all(f.exists() and state_count(f) >= RECORDED_STATES for f in files.values()):
            assert time.monotonic() < deadline, (
                f'fewer than {RECORDED_STATES} states on disk in {START_TIMEOUT} s: '
                + str({kind: state_count(f) if f.exists() else None
                       for kind, f in files.items()}))
            assert not sil_set.exited() and recorder.process.poll() is None, sil_set.exited()
            time.sleep(0.25)  # a poll: each look reads the files through
        plant = next(node for node in sil_set.nodes if node.name == 'plant')
        for process in (plant.process, recorder.process):
            os.killpg(process.pid, signal.SIGKILL)
        for process in (plant.process, recorder.process):
            assert process.wait(timeout=10) == -signal.SIGKILL
    finally:
        recorder.stop()
        sil_set.stop()
    for bag in bags.values():
        assert sorted(os.listdir(bag)) == [f'{bag.name}_0.mcap'], 'no metadata.yaml'
    return bags


def copy_of(bag, tmp_path):
    return shutil.copytree(bag, tmp_path / bag.name)


def run_reindex(env, *args, ros2_run=False):
    """``ros2 run qc_bag reindex ARGS``, or (quicker: one Python start-up less) the same
    executable run directly."""
    from ament_index_python.packages import get_package_prefix

    command = (['ros2', 'run', 'qc_bag', 'reindex'] if ros2_run
               else [os.path.join(get_package_prefix('qc_bag'), 'lib', 'qc_bag', 'reindex')])
    return subprocess.run([*command, *map(str, args)], env=env, capture_output=True, text=True,
                          timeout=TIMEOUT)


def check_reindexed(bag, before, topics_before):
    """The reindexed ``bag`` holds ``before`` (the file's complete messages), for rosbags,
    mcap's indexed reader, qc_bag's reader and its metadata.yaml."""
    from rosbags.rosbag2 import Reader

    from qc_bag.bag_reader import open_bag

    mcap_path = bag / f'{bag.name}_0.mcap'
    meta = load_metadata(bag)
    counts = {}
    for topic, *_ in before:
        counts[topic] = counts.get(topic, 0) + 1
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == [mcap_path.name] == [f['path'] for f in meta['files']]
    assert meta['message_count'] == meta['files'][0]['message_count'] == len(before)
    times = [log_time for _, log_time, *_ in before]
    assert meta['starting_time']['nanoseconds_since_epoch'] == min(times)
    assert meta['duration']['nanoseconds'] == max(times) - min(times)
    listed = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in listed.items()} == counts
    for name, (schema_name, _, _, channel_metadata) in topics_before.items():
        tm = listed[name]['topic_metadata']
        assert tm['type'] == schema_name and tm['serialization_format'] == 'cdr'
        assert tm['offered_qos_profiles'] == channel_metadata['offered_qos_profiles'] != ''
        assert tm['type_description_hash'] == channel_metadata['topic_type_hash']
        assert tm['type_description_hash'].startswith('RIHS01_')

    # rosbags, as a rosbag2 folder (every message decoded) and as a bare .mcap
    decoded = read_bag(bag)
    assert {topic: len(msgs) for topic, msgs in decoded.items()} == counts
    assert {len(m.position) for m in decoded['/state']} == {3}
    with Reader(mcap_path) as reader:
        assert reader.message_count == len(before)
        assert {c.topic: c.msgcount for c in reader.connections} == counts
    # mcap's indexed reader: the same messages, bytes, times and sequence numbers, in order
    after, topics_after, summary = indexed_messages(mcap_path)
    assert summary.statistics.message_count == len(before)
    assert after == before
    assert topics_after == topics_before
    # qc_bag's own reader (ros2 bag info, replay, report), now from metadata.yaml
    reopened = open_bag(bag)
    assert not reopened.truncated and reopened.message_count == len(before)
    assert sum(1 for _ in reopened.messages()) == len(before)


@pytest.mark.parametrize('kind', ['plant', 'record'])
def test_killed_bag_opens_in_every_reader_after_reindex(killed_bags, kind, ros_env, tmp_path):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader

    bag = copy_of(killed_bags[kind], tmp_path)
    mcap_path = bag / f'{bag.name}_0.mcap'
    before, topics_before = complete_messages(mcap_path)
    assert set(TOPICS) <= set(topics_before)
    assert sum(topic == '/state' for topic, *_ in before) >= RECORDED_STATES
    # before: rosbags and mcap's indexed reader refuse the bag
    with pytest.raises(FileNotFoundError, match='metadata'):
        Reader(bag).open()
    with pytest.raises(ReaderError, match='magic'):
        Reader(mcap_path).open()
    with pytest.raises((McapError, ValueError, struct.error)), open(mcap_path, 'rb') as f:
        list(make_reader(f).iter_messages())

    proc = run_reindex(ros_env, bag, ros2_run=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'{mcap_path.name}: {len(before)} messages on ' in proc.stdout, proc.stdout
    assert 'rewritten with summary, index and footer' in proc.stdout
    assert sorted(os.listdir(bag)) == sorted([mcap_path.name, 'metadata.yaml']), 'no temporary'
    check_reindexed(bag, before, topics_before)


def test_a_torn_last_record_is_dropped_and_every_complete_message_kept(killed_bags, ros_env,
                                                                      tmp_path):
    bag = copy_of(killed_bags['plant'], tmp_path)
    mcap_path = bag / f'{bag.name}_0.mcap'
    full = len(complete_messages(mcap_path)[0])
    # a recorder killed while writing a chunk: the file ends inside it
    os.truncate(mcap_path, os.path.getsize(mcap_path) * 3 // 5)
    before, topics_before = complete_messages(mcap_path)
    assert 0 < len(before) < full

    proc = run_reindex(ros_env, bag)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f'{len(before)} messages on ' in proc.stdout
    assert 'bytes of a torn last record dropped' in proc.stdout, proc.stdout
    check_reindexed(bag, before, topics_before)


@needs_stand_in
def test_ros2_bag_reindex_repairs_a_killed_bag(killed_bags, ros_env, tmp_path):
    bag = copy_of(killed_bags['record'], tmp_path)
    before, topics_before = complete_messages(bag / f'{bag.name}_0.mcap')
    result = ros2(ros_env, 'bag', 'reindex', str(bag), '-s', 'mcap', timeout=TIMEOUT)
    assert result.returncode == 0, result.stdout + result.stderr
    check_reindexed(bag, before, topics_before)
    refused = ros2(ros_env, 'bag', 'reindex', str(tmp_path / 'absent'), timeout=TIMEOUT)
    assert_one_line_refusal(refused, str(tmp_path / 'absent'), 'does not exist')


def test_a_healthy_bag_is_left_as_it_is(killed_bags, ros_env, tmp_path):
    bag = copy_of(killed_bags['record'], tmp_path)
    assert run_reindex(ros_env, bag).returncode == 0
    files, meta = digest(bag), load_metadata(bag)
    before, topics_before = complete_messages(bag / f'{bag.name}_0.mcap')

    again = run_reindex(ros_env, bag)  # a closed bag: as rosbag2, only metadata.yaml written
    assert again.returncode == 0, again.stderr
    assert 'complete' in again.stdout and 'left as it is' in again.stdout, again.stdout
    assert digest(bag) == files and load_metadata(bag) == meta
    (bag / 'metadata.yaml').unlink()  # lost: made again from the file
    assert run_reindex(ros_env, bag).returncode == 0
    assert digest(bag) == files and load_metadata(bag) == meta
    check_reindexed(bag, before, topics_before)


def test_a_closed_bag_keeps_its_metadata(ros_env, tmp_path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from qc_bag.bag_writer import BagWriter, qos_profile_dict

    bag = tmp_path / 'closed'
    with BagWriter(str(bag), custom_data={'run': 'mine', 'note': 'kept'}) as writer:
        writer.add_topic('/state', 'sensor_msgs/msg/JointState',
                         [qos_profile_dict('keep_last', 100, durability='transient_local')])
        for step in range(50):
            msg = JointState(name=['a'], position=[float(step)])
            writer.write('/state', serialize_message(msg), 1_000_000 * step + 7)
    files, meta = digest(bag), load_metadata(bag)
    (bag / 'metadata.yaml').unlink()

    proc = run_reindex(ros_env, bag)
    assert proc.returncode == 0, proc.stderr
    assert digest(bag) == files, 'a closed bag is not rewritten'
    assert load_metadata(bag) == meta  # custom_data and ros_distro from the file's record


def test_a_bag_still_being_written_is_refused(killed_bags, ros_env, tmp_path):
    bag = copy_of(killed_bags['record'], tmp_path)
    mcap_path = bag / f'{bag.name}_0.mcap'
    files = digest(bag)
    with open(mcap_path, 'ab'):  # as a recorder holds it
        proc = run_reindex(ros_env, bag)
    assert_one_line_refusal(proc, mcap_path.name, 'open for writing', str(os.getpid()))
    assert digest(bag) == files


def _closed_bag(folder, corrupt=False):
    """A bag closed by qc_bag's writer (chunks not compressed); with ``corrupt``, one byte of
    its message changed and its end cut off (as if its recorder had been killed)."""
    from qc_bag.bag_writer import BagWriter

    with BagWriter(str(folder), compression='none') as writer:
        writer.add_topic('/state', 'sensor_msgs/msg/JointState')
        writer.write('/state', b'\x00\x01\x00\x00' + b'MARK' * 8, 1)
    if corrupt:
        path = folder / f'{folder.name}_0.mcap'
        data = bytearray(path.read_bytes())
        data[data.index(b'MARKMARK')] ^= 0xFF
        path.write_bytes(bytes(data[:-100]))
        (folder / 'metadata.yaml').unlink()


@pytest.mark.parametrize('case', ['missing', 'file', 'fifo', 'empty folder', 'user folder',
                                  'fifo file', 'not mcap', 'empty file', 'corrupt',
                                  'fifo metadata', 'storage'])
def test_what_is_not_a_killed_bag_is_refused_in_one_line(case, ros_env, tmp_path):
    folder = tmp_path / 'bag'
    args, named = [folder], [str(folder)]
    if case == 'missing':
        named.append('does not exist')
    elif case == 'file':
        folder.write_bytes(b'\x89MCAP0\r\n')
        named.append('not a folder')
    elif case == 'fifo':
        os.mkfifo(folder)
        named.append('not a folder')
    else:
        folder.mkdir()
    if case == 'user folder':
        (folder / 'notes.txt').write_text('mine')
        named += ['no NAME_N.mcap file', 'notes.txt']
    elif case == 'empty folder':
        named.append('no NAME_N.mcap file')
    elif case == 'fifo file':
        os.mkfifo(folder / 'bag_0.mcap')
        named += ['bag_0.mcap', 'not a regular file']
    elif case == 'not mcap':
        (folder / 'bag_0.mcap').write_text('time,state\n0,1\n')
        named += ['bag_0.mcap', 'not an MCAP file']
    elif case == 'empty file':
        (folder / 'bag_0.mcap').write_bytes(b'')
        named += ['bag_0.mcap', 'empty file']
    elif case == 'corrupt':
        folder.rmdir()
        _closed_bag(folder, corrupt=True)
        named += ['bag_0.mcap', 'corrupt', 'nothing was changed']
    elif case == 'fifo metadata':
        folder.rmdir()
        _closed_bag(folder)
        (folder / 'metadata.yaml').unlink()
        os.mkfifo(folder / 'metadata.yaml')
        named.append('metadata.yaml')
    elif case == 'storage':
        args, named = ['-s', 'sqlite3', folder], ['sqlite3', 'mcap']
    files = digest(folder) if folder.is_dir() else None

    proc = run_reindex(ros_env, *args)
    assert_one_line_refusal(proc, *named)
    assert proc.stdout == ''
    if files is not None:
        assert digest(folder) == files, 'nothing is changed'
    else:
        assert not folder.is_dir()
