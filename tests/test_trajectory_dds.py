"""``episode_trajectory``: once per ended episode, the plant's states and the forces it took, the
same floats as the ``state`` and ``actuator_force`` messages of that episode; a standard
``std_msgs/msg/Float64MultiArray`` that rosbags decodes with its own Jazzy types."""

import numpy as np
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from support.episodes import DT, LQR_K, POTHOLE

from qc_client.sil_client import SilClient
from qc_common.episode import Outcome
from qc_common.qos import STREAM_QOS

COLUMNS = 'stamp_ns,z1,z2,zr,z1_dot,z2_dot,zr_dot,actuator_force'  # docs/topics.md
REALISTIC = {'force_limit': 400.0, 'actuator_time_constant': 0.01, 'tire_lift_off': True}


def _rows(msg):
    """(episode, rows) read by the layout docs/topics.md gives, with no project code."""
    rows_dim, columns_dim = msg.layout.dim
    assert columns_dim.label == COLUMNS and columns_dim.size == 8
    assert columns_dim.stride == 8 and rows_dim.stride == 8 * rows_dim.size
    return rows_dim.label, np.array(msg.data, dtype=np.float64).reshape(rows_dim.size, 8)


def _assert_same_floats(rows, result):
    """Bit for bit: the stamps, states and forces of the streams (NaN-free)."""
    stamps = np.round(result.time * 1e9).astype(np.int64)
    np.testing.assert_array_equal(rows[:, 0].astype(np.int64), stamps)
    assert rows[:, 1:].tobytes() == np.column_stack(
        [result.positions, result.velocities, result.force]).tobytes()


def test_trajectory_holds_the_streams_floats_bit_for_bit(start_set, ros_node):
    start_set(road={**POTHOLE, 'amplitude': 0.12},
              plant={'autostart': False, 'duration': 0.6, 'dt': DT, 'real_time_factor': 0.0},
              controller={'gains': LQR_K})
    node, spinner = ros_node
    received = []
    subscription = node.create_subscription(
        Float64MultiArray, 'episode_trajectory', received.append, STREAM_QOS, raw=True)
    client = SilClient(node, spinner)  # takes the state and actuator_force streams
    client.wait_until_connected(timeout_sec=20.0)
    assert spinner.spin_until(lambda: subscription.get_publisher_count() >= 1, 10.0)
    ideal = {'force_limit': 0.0, 'actuator_time_constant': 0.0, 'tire_lift_off': False}
    for count, (name, plant) in enumerate((('ideal', ideal), ('realistic', REALISTIC)), 1):
        client.set_parameters('plant', plant)
        result = client.run_episode(name, timeout_sec=60.0)
        assert result.outcome is Outcome.DONE and not np.isnan(result.force).any()
        assert spinner.spin_until(lambda count=count: len(received) == count, 10.0)
        episode, rows = _rows(deserialize_message(received[-1], Float64MultiArray))
        assert episode == name and len(rows) == result.status.states
        _assert_same_floats(rows, result)
    # one that is stopped: the last state's force is the controller's answer after the end
    client.set_parameters('plant', {'duration': 30.0, 'real_time_factor': 1.0})
    name = client.start_episode('stopped')
    assert spinner.spin_until(lambda: client.states_received() > 200, 20.0)
    client.stop_episode(name)
    result = client.wait_for_episode(name, timeout_sec=30.0)
    assert result.outcome is Outcome.STOPPED and not np.isnan(result.force).any()
    assert spinner.spin_until(lambda: len(received) == 3, 10.0)
    episode, rows = _rows(deserialize_message(received[-1], Float64MultiArray))
    assert episode == 'stopped' and len(rows) == result.status.states
    _assert_same_floats(rows, result)


def test_trajectory_client_scores_the_same_episode_as_the_streams(start_set, ros_node):
    """The tuner's way (``SilClient(trajectory=True)``: no stream reader) returns what the
    streams' client returns for the same gains, bit for bit."""
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.5, 'dt': DT},
              controller={'gains': LQR_K})
    node, spinner = ros_node
    by_trajectory = SilClient(node, spinner, trajectory=True)
    by_trajectory.wait_until_connected(timeout_sec=20.0)
    first = by_trajectory.run_episode('by_trajectory', timeout_sec=60.0)
    by_trajectory.close()
    by_streams = SilClient(node, spinner)
    by_streams.wait_until_connected(timeout_sec=20.0)
    second = by_streams.run_episode('by_streams', timeout_sec=60.0)
    assert first.outcome is second.outcome is Outcome.DONE
    for a, b in ((first.time, second.time), (first.positions, second.positions),
                 (first.velocities, second.velocities), (first.force, second.force)):
        assert a.shape == b.shape and a.tobytes() == b.tobytes()


def test_recorded_trajectory_reads_with_rosbags_own_types(start_set, ros_node, tmp_path):
    """Recorded by the plant's bag with nobody subscribed; rosbags decodes it with its built-in
    Jazzy ``std_msgs`` (no definition from the bag)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / 'trajectory_bag'
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.3, 'dt': DT,
                                   'record_bag': str(bag),
                                   'record_topics': ['episode_trajectory', 'episode_status']})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    statuses = [client.run_episode(name, timeout_sec=60.0).status for name in ('one', 'two')]
    client.set_parameters('plant', {'record_bag': ''})  # closes the bag
    typestore = get_typestore(Stores.ROS2_JAZZY)
    assert spinner.spin_until(lambda: (bag / 'metadata.yaml').exists(), 10.0)
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == '/episode_trajectory']
        assert [c.msgtype for c in connections] == ['std_msgs/msg/Float64MultiArray']
        messages = [typestore.deserialize_cdr(raw, c.msgtype)
                    for c, _, raw in reader.messages(connections=connections)]
    assert [m.layout.dim[0].label for m in messages] == ['one', 'two']
    for msg, status in zip(messages, statuses):
        assert msg.layout.dim[1].label == COLUMNS
        rows = msg.data.reshape(msg.layout.dim[0].size, 8)
        assert len(rows) == status.states and not np.isnan(rows).any()
        np.testing.assert_array_equal(rows[:, 0], np.arange(status.states) * round(DT * 1e9))
