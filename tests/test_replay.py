"""``ros2 bag info`` and ``replay`` (``ros2 bag play``) on a bag the real recorder made of a real
road + plant + controller run paced to the wall clock (so messages are ~1 ms apart).

The expected values come from the bag read with the ``mcap`` library directly, not through
``qc_bag.bag_reader``; the replayed messages are taken by a fresh raw subscriber in the test.
"""

import re
import subprocess
import time

import numpy as np
import pytest
from support.bags import (
    DATA_TOPICS,
    JOINT_STATE,
    load_metadata,
    on_every_topic,
    wait_recorder_subscribed,
    wait_until_recorded,
)
from support.episodes import DT, LQR_K, POTHOLE

from qc_client.sil_client import SilClient

TOPICS = DATA_TOPICS + ('/episode_status',)


def read_mcap_directly(path):
    """[(topic, schema name, log_time, data)] in log-time order, with the mcap library."""
    from mcap.reader import make_reader

    with open(path, 'rb') as f:
        return [(c.topic, s.name, m.log_time, m.data)
                for s, c, m in make_reader(f).iter_messages(log_time_order=True)]


def record_paced_episode(start_set, start_node, ros_node, bag):
    sil_set = start_set(road=POTHOLE, controller={'gains': LQR_K},
                        plant={'autostart': False, 'duration': 1.0, 'dt': DT,
                               'real_time_factor': 1.0})
    recorder = start_node('qc_bag', 'record', [*TOPICS, '-o', str(bag)])
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    wait_recorder_subscribed(spinner, node, TOPICS, recorder)
    result = client.run_episode(timeout_sec=60.0)
    wait_until_recorded(spinner, bag, '/state', result.status.states)
    assert recorder.stop() == 0, recorder.log()
    client.close()
    sil_set.stop()  # nothing live publishes the replayed topics any more


def collect(subs, player, timeout=60.0):
    """Take every message from the raw subscriptions ``subs`` ({topic: subscription}) until
    the player has exited and nothing more comes: [(source_timestamp, topic, data, arrival)]
    (times in ns since the epoch)."""
    received = []
    deadline = time.monotonic() + timeout
    quiet_since = None
    while time.monotonic() < deadline:
        took = False
        for name, sub in subs.items():
            while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                data, info = taken
                # (the middleware's reception time where it gives one: polling adds no jitter)
                arrival = info.get('received_timestamp') or time.time_ns()
                received.append((info['source_timestamp'], name, data, arrival))
                took = True
        if took:
            quiet_since = None
        elif player.process.poll() is not None:
            quiet_since = quiet_since or time.monotonic()
            if time.monotonic() - quiet_since > 0.3:
                break
        time.sleep(0.001)  # arrival times are the middleware's: polling adds no jitter
    return received


def subscribe_to_player(ros_node, player, topics):
    """Raw subscriptions ({topic: subscription}) to ``topics`` ({topic: (type, qos)}), made
    once this node's graph holds the player's publishers of them.

    The player starts when it sees a subscriber of every topic, which is its side of the match
    only. A reader made before it knows the player's writers matches them later, and takes the
    first messages in one burst when it does (270 ms of them in one CI run). A reader made after
    it knows them matches them at once, so both sides have matched before the first message.
    """
    node, spinner = ros_node
    assert spinner.spin_until(
        lambda: on_every_topic(node, 'rosbag2_player', topics, 'publishers'), 20.0), player.log()
    return {name: node.create_subscription(msg_type, name, lambda _: None, qos, raw=True)
            for name, (msg_type, qos) in topics.items()}


def parse_info(text):
    fields, topics = {}, {}
    for line in text.splitlines():
        match = re.match(r'^(\S[^:]*):\s+(.*)$', line)
        if match:
            fields[match.group(1)] = match.group(2)
        topic = re.search(r'Topic: (\S+) \| Type: (\S+) \| Count: (\d+) \| '
                          r'Serialization Format: (\S+)$', line)
        if topic:
            topics[topic.group(1)] = (topic.group(2), int(topic.group(3)), topic.group(4))
    return fields, topics


def check_info(bag, ros_env, messages):
    meta = load_metadata(bag)
    proc = subprocess.run(['ros2', 'bag', 'info', str(bag)], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    fields, topics = parse_info(proc.stdout)
    assert fields['Files'] == meta['relative_file_paths'][0]
    assert fields['Storage id'] == 'mcap' and fields['ROS Distro'] == 'jazzy'
    assert re.fullmatch(r'\d+\.\d KiB|\d+\.\d MiB', fields['Bag size']), fields['Bag size']
    assert int(fields['Messages']) == len(messages)
    counts = {}
    for topic, _, _, _ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    assert {t: c for t, (_, c, _) in topics.items()} == counts
    assert set(topics) == set(TOPICS)
    for name in DATA_TOPICS:
        assert topics[name][0] == JOINT_STATE and topics[name][2] == 'cdr'
    assert topics['/episode_status'][0] == 'std_msgs/msg/String'
    times = [t for _, _, t, _ in messages]
    start, end = min(times), max(times)

    def seconds_ms(ns):
        return f'{ns // 10**9}.{ns // 10**6 % 1000:03d}'

    assert fields['Duration'] == seconds_ms(end - start) + 's'
    assert fields['Start'].endswith(f'({seconds_ms(start)})'), fields['Start']
    assert fields['End'].endswith(f'({seconds_ms(end)})'), fields['End']
    # a 1 s episode paced to the wall clock, by the plant's send times: log times are receive
    # times, and a recorder the plant matched late gets the streams' first messages in a burst
    from mcap.reader import make_reader

    with open(bag / meta['relative_file_paths'][0], 'rb') as f:
        sent = [m.publish_time for _, c, m in make_reader(f).iter_messages()
                if c.topic == '/state']
    assert 0.9 < (max(sent) - min(sent)) / 1e9 < 3.0
    names = subprocess.run(['ros2', 'bag', 'info', '-t', str(bag)], env=ros_env,
                           capture_output=True, text=True, timeout=60)
    assert sorted(names.stdout.split()) == sorted(TOPICS)


def test_info_and_replay_of_a_recorded_run(start_set, start_node, ros_node, ros_env, tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from qc_common.qos import EPISODE_QOS, STREAM_QOS

    bag = tmp_path / 'paced'
    record_paced_episode(start_set, start_node, ros_node, bag)
    meta = load_metadata(bag)
    messages = read_mcap_directly(bag / meta['relative_file_paths'][0])
    assert sum(1 for m in messages if m[0] == '/state') > 900

    # (a) ros2 bag info
    check_info(bag, ros_env, messages)

    # (b) replay into a fresh raw subscriber
    player = start_node('qc_bag', 'replay', [str(bag), '--rate', '1',
                                                 '--wait-for-subscribers', '20'])
    subs = subscribe_to_player(ros_node, player, {
        name: (String, EPISODE_QOS) if name == '/episode_status' else (JointState, STREAM_QOS)
        for name in TOPICS})
    received = collect(subs, player)
    player.process.wait(timeout=30)
    assert player.process.returncode == 0, player.log()
    assert f'published {len(messages)} messages' in player.log()

    # byte for byte, in order (per topic, and overall by publication time)
    for name in TOPICS:
        assert [d for _, t, d, _ in received if t == name] == [
            d for t, _, _, d in messages if t == name], name
    received.sort(key=lambda r: r[0])
    assert [(t, d) for _, t, d, _ in received] == [(t, d) for t, _, _, d in messages]

    # timing at --rate 1 on /state (~1 ms apart on average, in bursts as received): the span
    # from the 2nd to the 98th percentile message (a stall of this process at either end of the
    # run bunches the arrivals there) and the typical (median) gap over 50 messages (~50 ms)
    # within 10 %; each message's
    # time, against the recorded one, off the common (median) offset by less than 10 % of the
    # span (95 % of them) and typically by less than 5 ms (a stall of a loaded machine, caught
    # up after, fails none of these)
    recorded = np.array([lt for t, _, lt, _ in messages if t == '/state'], dtype=np.int64)
    assert 0.5e6 < np.mean(np.diff(recorded)) < 2e6
    for column in (0, 3):  # publication times, then arrival times
        replayed = np.array([r[column] for r in received if r[1] == '/state'], dtype=np.int64)
        first, last = len(recorded) // 50, len(recorded) - 1 - len(recorded) // 50
        span_rec = recorded[last] - recorded[first]
        span_rep = replayed[last] - replayed[first]
        assert abs(span_rep / span_rec - 1) < 0.10, (column, span_rec, span_rep)
        gap_rec, gap_rep = np.diff(recorded[::50]), np.diff(replayed[::50])
        error = np.abs(gap_rep - gap_rec) / gap_rec
        assert np.median(error) < 0.10, (column, gap_rec, gap_rep)
        lag = replayed - recorded
        lag -= int(np.median(lag))
        assert np.percentile(np.abs(lag), 95) < 0.10 * span_rec, (column, lag)
        assert np.median(np.abs(lag)) < 5e6, (column, np.median(np.abs(lag)))
    all_rec = np.array([lt for _, _, lt, _ in messages], dtype=np.int64)
    all_rep = np.array([r[0] for r in received], dtype=np.int64)
    assert abs((all_rep[-1] - all_rep[0]) / (all_rec[-1] - all_rec[0]) - 1) < 0.10


def test_replay_rate_and_topic_selection(start_set, start_node, ros_node, tmp_path):
    """--rate 2 halves the span; --topics plays only what it names; --start-offset skips."""
    from sensor_msgs.msg import JointState

    from qc_common.qos import STREAM_QOS

    bag = tmp_path / 'paced'
    record_paced_episode(start_set, start_node, ros_node, bag)
    meta = load_metadata(bag)
    messages = read_mcap_directly(bag / meta['relative_file_paths'][0])
    node, _ = ros_node
    road = [(lt, d) for t, _, lt, d in messages if t == '/road_profile']
    offset = 0.5
    first = min(lt for _, _, lt, _ in messages) + int(offset * 1e9)
    expected = [d for lt, d in road if lt >= first]
    assert 0 < len(expected) < len(road)
    other = node.create_subscription(JointState, '/state', lambda _: None, STREAM_QOS,
                                     raw=True)
    player = start_node('qc_bag', 'replay', [
        str(bag), '--rate', '2', '--topics', 'road_profile', '--start-offset', str(offset),
        '--wait-for-subscribers', '20'])
    sub = subscribe_to_player(ros_node, player,
                              {'/road_profile': (JointState, STREAM_QOS)})['/road_profile']
    got = [(r[0], r[2]) for r in collect({'/road_profile': sub}, player)]
    assert player.process.wait(timeout=30) == 0, player.log()
    assert [d for _, d in got] == expected
    assert other.handle.take_message(other.msg_type, True) is None
    span_rec = [lt for lt, _ in road if lt >= first]
    span_rec = span_rec[-1] - span_rec[0]
    span_rep = got[-1][0] - got[0][0]
    assert abs(span_rep / (span_rec / 2) - 1) < 0.10, (span_rec, span_rep)


def test_loop_and_clock_until_sigint(start_set, start_node, ros_node, tmp_path):
    """--loop plays the bag again and again, --clock 100 publishes the bag's time on /clock at
    100 Hz, and SIGINT stops the player cleanly (exit 0)."""
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from qc_common.qos import STREAM_QOS

    bag = tmp_path / 'paced'
    record_paced_episode(start_set, start_node, ros_node, bag)
    meta = load_metadata(bag)
    messages = read_mcap_directly(bag / meta['relative_file_paths'][0])
    road = [d for t, _, _, d in messages if t == '/road_profile']
    start = min(lt for _, _, lt, _ in messages)
    end = max(lt for _, _, lt, _ in messages)
    node, _ = ros_node
    sub = node.create_subscription(JointState, '/road_profile', lambda _: None, STREAM_QOS,
                                   raw=True)
    clock = node.create_subscription(Clock, '/clock', lambda _: None, STREAM_QOS)
    player = start_node('qc_bag', 'replay', [
        str(bag), '--loop', '--clock', '100', '--topics', '/road_profile',
        '--wait-for-subscribers', '20'])
    got, clocks = [], []
    deadline = time.monotonic() + 60.0
    while len(got) < 2 * len(road) + 10 and time.monotonic() < deadline:
        if (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
            got.append(taken[0])
        elif (taken := clock.handle.take_message(clock.msg_type, False)) is not None:
            clocks.append((taken[0].clock.sec * 10**9 + taken[0].clock.nanosec,
                           taken[1]['source_timestamp']))
        else:
            time.sleep(0.001)
    assert player.process.poll() is None, player.log()
    assert player.stop() == 0, player.log()
    assert got[:2 * len(road)] == road + road  # played twice over, byte for byte
    assert len(clocks) > 100
    stamps = np.array([c for c, _ in clocks])
    assert np.all((stamps >= start) & (stamps <= end + 20 * 10**6))
    assert np.sum(np.diff(stamps) < 0) >= 1  # went back to the start on looping
    # within one loop, /clock follows the wall clock at --rate 1, ~100 Hz
    first_loop = clocks[:int(np.argmax(np.diff(stamps) < 0)) + 1]
    if len(first_loop) > 20:
        bag_span = first_loop[-1][0] - first_loop[0][0]
        wall_span = first_loop[-1][1] - first_loop[0][1]
        assert abs(bag_span / wall_span - 1) < 0.10, (bag_span, wall_span)
        assert 50 < len(first_loop) / (wall_span / 1e9) < 150


@pytest.mark.parametrize('command', [['ros2', 'bag', 'play'], ['ros2', 'run', 'qc_bag',
                                                              'replay']])
@pytest.mark.parametrize('kind', ['missing', 'corrupt', 'empty dir', 'bad rate'])
def test_bad_bag_exits_2_with_one_line(ros_env, tmp_path, command, kind):
    args = {'missing': [str(tmp_path / 'nope')],
            'corrupt': [str(tmp_path / 'garbage.mcap')],
            'empty dir': [str(tmp_path / 'empty')],
            'bad rate': [str(tmp_path / 'garbage.mcap'), '--rate', '-1']}[kind]
    (tmp_path / 'garbage.mcap').write_bytes(b'not an mcap file at all')
    (tmp_path / 'empty').mkdir()
    proc = subprocess.run([*command, *args], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'error' in lines[0], proc.stderr
    if kind != 'bad rate':
        assert args[0] in lines[0]


def test_info_of_a_missing_bag_is_one_line(ros_env, tmp_path):
    proc = subprocess.run(['ros2', 'bag', 'info', str(tmp_path / 'nope')], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert proc.stderr.strip().splitlines() == [f"bag '{tmp_path / 'nope'}': does not exist"]


def test_replayed_states_drive_a_live_controller_to_the_recorded_forces(start_set, start_node,
                                                                         ros_node, tmp_path):
    from sensor_msgs.msg import JointState

    from qc_client.processes import ros_args
    from qc_common.cdr import read_stamp_ns
    from qc_common.qos import STREAM_PUBLISHER_QOS

    bag = tmp_path / 'paced'
    record_paced_episode(start_set, start_node, ros_node, bag)  # and stops that node set
    meta = load_metadata(bag)
    messages = read_mcap_directly(bag / meta['relative_file_paths'][0])
    states = [d for t, _, _, d in messages if t == '/state']
    recorded = {read_stamp_ns(d): d for t, _, _, d in messages if t == '/actuator_force'}
    assert len(recorded) > 900

    # a fresh controller with the recorded gains, fed only the recorded states
    start_node('qc_controller', 'controller', ros_args(parameters={'gains': LQR_K}))
    node, spinner = ros_node
    # transient local: a force published before this reader is matched is still delivered
    forces = node.create_subscription(JointState, '/actuator_force', lambda _: None,
                                      STREAM_PUBLISHER_QOS, raw=True)
    assert spinner.spin_until(lambda: forces.get_publisher_count() >= 1, 20.0)
    player = start_node('qc_bag', 'replay', [str(bag), '--topics', '/state',
                                                 '--wait-for-subscribers', '20'])
    received = collect({'/actuator_force': forces}, player)
    assert player.process.wait(timeout=30) == 0, player.log()
    assert len(received) == len(states)  # one answer to every state
    live = {read_stamp_ns(d): d for _, _, d, _ in received}
    assert set(live) == set(recorded)
    assert all(live[stamp] == recorded[stamp] for stamp in recorded)  # byte for byte
