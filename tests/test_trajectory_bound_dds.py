"""The plant over DDS keeps no trajectory for an episode longer than ``MAX_TRAJECTORY_STEPS``
while ``episode_trajectory`` is read: a warning when it starts, its end report's ``reason``
says so, and no message comes for it (the next episode's is the first)."""

from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from support.episodes import DT, LQR_K, POTHOLE

from qc_client.sil_client import SilClient
from qc_common.episode import Outcome
from qc_common.qos import STREAM_QOS
from qc_plant.trajectory import MAX_TRAJECTORY_STEPS, trajectory_not_kept


def test_an_episode_beyond_the_bound_sends_no_trajectory_and_says_why(start_set, ros_node):
    steps = MAX_TRAJECTORY_STEPS + 1
    sil_set = start_set(road=POTHOLE, plant={'autostart': False, 'dt': DT,
                                             'duration': steps * DT},
                        controller={'gains': LQR_K})
    plant = next(n for n in sil_set.nodes if n.name == 'plant')
    node, spinner = ros_node
    received = []
    subscription = node.create_subscription(
        Float64MultiArray, 'episode_trajectory', received.append, STREAM_QOS, raw=True)
    client = SilClient(node, spinner)
    client.wait_until_connected(timeout_sec=20.0)
    assert spinner.spin_until(lambda: subscription.get_publisher_count() >= 1, 10.0)
    name = client.start_episode('long')
    assert plant.wait_for_output(f"episode 'long': {trajectory_not_kept(steps)}", 20.0), \
        plant.log()[-2000:]
    assert spinner.spin_until(lambda: client.states_received() > 100, 20.0)
    client.stop_episode(name)
    long = client.wait_for_episode(name, timeout_sec=30.0)
    assert long.outcome is Outcome.STOPPED
    assert long.status.reason == f'stop requested; {trajectory_not_kept(steps)}'
    client.set_parameters('plant', {'duration': 0.05})
    short = client.run_episode('short', timeout_sec=60.0)
    assert short.outcome is Outcome.DONE and short.status.reason == ''
    # one writer, in order: a trajectory of 'long' would have come before this one
    assert spinner.spin_until(lambda: len(received) >= 1, 10.0)
    labels = [deserialize_message(m, Float64MultiArray).layout.dim[0].label for m in received]
    assert labels == ['short']
