"""Reading the bags the tests make, with readers other than the project's, and waiting for a
recorder."""

import yaml

from qc_bag.record import RECORDER_READY

DATA_TOPICS = ('/road_profile', '/state', '/actuator_force')
JOINT_STATE = 'sensor_msgs/msg/JointState'


def wait_recorder_subscribed(spinner, node, topics, recorder, timeout=20.0):
    """Spin until the recorder node subscribes to every topic in ``topics`` and says (in its
    log) that each subscription is matched with a publisher, so it misses no message."""
    def subscribed():
        return all(any(info.node_name == 'rosbag2_recorder'
                       for info in node.get_subscriptions_info_by_topic(topic))
                   for topic in topics) and RECORDER_READY in recorder.log()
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
