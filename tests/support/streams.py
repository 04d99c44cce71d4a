"""Every message of one JointState topic, by stamp, taken on a test node's fast path."""

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from qc_common.qos import STREAM_QOS


class JointStateStream:
    """Collects ``topic`` (relative to the test node) from the moment it is made."""

    def __init__(self, ros_node, topic):
        node, spinner = ros_node
        self.spinner = spinner
        self.by_stamp = {}
        self.sub = node.create_subscription(JointState, topic, self._take, STREAM_QOS,
                                            callback_group=spinner.hot_group, raw=True)

    def _take(self, data):
        msg = deserialize_message(data, JointState)
        self.by_stamp[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = msg

    def wait_matched(self, timeout=10.0):
        assert self.spinner.spin_until(lambda: self.sub.get_publisher_count() > 0, timeout)

    def wait_for(self, count, timeout=20.0):
        assert self.spinner.spin_until(lambda: len(self.by_stamp) >= count, timeout), \
            f'{len(self.by_stamp)} of {count} messages'

    def values(self, field, time):
        """``field`` (position, velocity, effort) of the messages stamped ``time`` [s],
        ``(n, k)``."""
        return np.array([list(getattr(self.by_stamp[round(t * 1e9)], field)) for t in time])

    def deflection_states(self, time):
        """A ``state_estimate`` as ``[z1 - z2, z1', z2 - zr, z2']`` (its positions are heights
        above the road under the wheel)."""
        p, v = self.values('position', time), self.values('velocity', time)
        return np.column_stack([p[:, 0] - p[:, 1], v[:, 0], p[:, 1], v[:, 1]])
