"""Reading the bags the tests make, with readers other than the project's, and waiting for a
recorder."""

import json

import numpy as np
import yaml

from qc_bag.record import RECORDER_READY

DATA_TOPICS = ('/road_profile', '/state', '/actuator_force')
JOINT_STATE = 'sensor_msgs/msg/JointState'


def on_every_topic(node, node_name, topics, endpoints):
    """True if ``node``'s graph shows the node ``node_name`` among the ``endpoints``
    ('publishers' or 'subscriptions') of every topic in ``topics``; by name, because writers
    and readers of a stopped node may linger in the graph a while."""
    info_by_topic = getattr(node, f'get_{endpoints}_info_by_topic')
    return all(any(info.node_name == node_name for info in info_by_topic(topic))
               for topic in topics)


def wait_recorder_subscribed(spinner, node, topics, recorder, timeout=20.0):
    """Spin until the recorder node subscribes to every topic in ``topics`` and says (in its
    log) that each subscription is matched with a publisher, so it misses no message."""
    def subscribed():
        return (on_every_topic(node, 'rosbag2_recorder', topics, 'subscriptions')
                and RECORDER_READY in recorder.log())
    assert spinner.spin_until(subscribed, timeout), 'recorder did not subscribe to ' + str(topics)


def wait_until_recorded(spinner, bag, topic, count, timeout=20.0):
    """Spin until the recorder writing ``bag`` has ``count`` messages of ``topic`` on disk (it
    ends a chunk at least every 0.5 s), read with the mcap library as a torn file."""
    from mcap.reader import NonSeekingReader

    def recorded():
        found = 0
        for path in bag.glob('*.mcap'):
            with open(path, 'rb') as f:
                try:
                    reader = NonSeekingReader(f, validate_crcs=False)
                    for _, channel, _ in reader.iter_messages(log_time_order=False):
                        found += channel.topic == topic
                except Exception:  # noqa: BLE001 - the record being written is torn
                    pass
        return found >= count
    assert spinner.spin_until(recorded, timeout), f'{bag}: fewer than {count} {topic} recorded'


def load_metadata(bag):
    with open(bag / 'metadata.yaml', encoding='utf-8') as f:
        return yaml.safe_load(f)['rosbag2_bagfile_information']


def read_bag(bag):
    """{topic: [decoded message]} with rosbags, types from the definitions in the bag."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typestore = get_typestore(Stores.EMPTY)
    out = {}
    with Reader(bag) as reader:
        for conn in reader.connections:
            typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(typestore.deserialize_cdr(raw, conn.msgtype))
    return out


def bag_episodes(bag, namespace):
    """``{episode name: {'status': [...], 'state': {stamp_ns: msg}, 'force': {stamp_ns:
    [effort[0], ...]}, 'applied': {stamp_ns: effort[0]}}}`` of the plant's bag, read with
    rosbags in log-time order: each ``started`` status opens the episode it names, and what
    follows it, until the next, is that episode's."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    topics = {f'{namespace}/{name}': name for name in (
        'episode_status', 'state', 'actuator_force', 'actuator_applied')}
    typestore = get_typestore(Stores.EMPTY)
    episodes, current = {}, None
    with Reader(bag) as reader:
        for conn in reader.connections:
            typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        wanted = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=wanted):
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            topic = topics[conn.topic]
            if topic == 'episode_status':
                status = json.loads(msg.data)
                if status['event'] == 'started':
                    assert status['episode'] not in episodes, f'{status} twice'
                    current = episodes[status['episode']] = {
                        'status': [], 'state': {}, 'force': {}, 'applied': {}}
                assert current is not None and status['episode'] in episodes, status
                episodes[status['episode']]['status'].append(status)
                continue
            assert current is not None, f'{conn.topic} before any episode started'
            stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
            if topic == 'state':  # a state sent again (step 0, unanswered) is the same
                first = current['state'].setdefault(stamp, msg)
                np.testing.assert_array_equal(first.position, msg.position)
            elif topic == 'actuator_force':
                current['force'].setdefault(stamp, []).append(float(msg.effort[0]))
            else:
                current['applied'][stamp] = float(msg.effort[0])
    return episodes


def episode_arrays(episode, steps, dt_ns):
    """time, positions (n, 3), velocities (n, 3), commanded force (n,) and the plant's
    reported applied force (n,) of one episode that ran its whole length."""
    finished = [s for s in episode['status'] if s['event'] == 'finished']
    assert len(finished) == 1 and finished[0]['outcome'] == 'done', episode['status']
    stamps = sorted(episode['state'])
    assert stamps == [k * dt_ns for k in range(steps + 1)], (len(stamps), stamps[:3])
    for stamp in stamps:  # one answer to each state (any repeat of it the same)
        answers = episode['force'].get(stamp)
        assert answers and len(set(answers)) == 1, (stamp, answers)
    assert sorted(episode['applied']) == stamps
    return (np.array(stamps) * 1e-9,
            np.array([episode['state'][s].position for s in stamps], dtype=float),
            np.array([episode['state'][s].velocity for s in stamps], dtype=float),
            np.array([episode['force'][s][0] for s in stamps]),
            np.array([episode['applied'][s] for s in stamps]))
