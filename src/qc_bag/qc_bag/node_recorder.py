"""Recording inside the node that sends and takes the messages (rosbag2's in-process recording).

An external recorder is one more DDS reader of every stream: each writer on the lock-step's
critical path serves it too, and its process competes for the cores. A node that records its
own traffic needs neither: it already holds each message's serialized bytes, the ones it
published or took (``raw=True``), and hands them over with ``record`` (a list append). It writes
them with ``write_pending`` when the loop leaves it time: the plant does so right after the
step's messages are out, while the controller computes its answer, and on a timer.

    recorder = NodeRecorder('recordings/run1', {'/state': ('sensor_msgs/msg/JointState',
                                                           [qos_profile_dict(...)])})
    recorder.record('/state', cdr_bytes)   # on the hot path
    recorder.write_pending()               # off it
    recorder.close()                       # summary + metadata.yaml

The bag is the one ``BagWriter`` writes (so everything that reads ``record``'s bags reads it),
chunks are ended at least every ``flush_period`` seconds (a killed process leaves a file that
reads up to its last chunk), and a topic appears in it with its first message, as with ``ros2
bag record``.
"""

import time

from qc_bag.bag_writer import BagWriter, qos_profile_dict

__all__ = ['NodeRecorder', 'offered_profile']


def offered_profile(qos):
    """The ``qos_profile_dict`` of an rclpy ``QoSProfile``."""
    return qos_profile_dict(
        history=qos.history.name, depth=qos.depth, reliability=qos.reliability.name,
        durability=qos.durability.name, deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds, liveliness=qos.liveliness.name,
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


class NodeRecorder:
    """A rosbag2 bag (storage ``mcap``) of messages a node sends and takes.

    Parameters
    ----------
    path : str
        The bag directory; it must not exist yet (BagWriterError otherwise).
    topics : dict
        ``{fully qualified name: (type name, offered QoS profiles)}`` of what may be recorded;
        the profiles are ``qos_profile_dict`` dicts, or a function returning them, called when
        the topic's first message is written (for topics whose publishers are elsewhere).
    custom_data : dict
        Strings for metadata.yaml's ``custom_data``.
    flush_period : float
        End the chunk in progress at least this often [s].
    """

    def __init__(self, path, topics, custom_data=None, flush_period=0.5):
        self._writer = BagWriter(path, flush_period=flush_period, custom_data=custom_data)
        self.path = self._writer.path
        self._topics = dict(topics)
        self._pending = []  # (topic, serialized bytes, log time [ns]) not yet written

    def record(self, topic, data, log_time=None):
        """Keep one message's serialized bytes, sent or received at ``log_time`` [ns since the
        epoch; default now], for the bag."""
        self._pending.append((topic, data, time.time_ns() if log_time is None else log_time))

    def write_pending(self):
        """Write what ``record`` kept, in order, and end the chunk if it is due."""
        pending, self._pending = self._pending, []
        writer = self._writer
        for topic, data, log_time in pending:
            if not writer.has_topic(topic):
                type_name, profiles = self._topics[topic]
                writer.add_topic(topic, type_name, profiles() if callable(profiles) else profiles)
            writer.write(topic, data, log_time)
        writer.flush_if_due()

    @property
    def message_count(self) -> int:
        return self._writer.message_count

    def close(self):
        """Write what is pending, then finish the MCAP file and write metadata.yaml."""
        try:
            self.write_pending()
        finally:  # even after a failed write (a full disk): the file is closed, its space freed
            self._writer.close()
