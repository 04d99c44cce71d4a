"""Copies of the messages the plant sends and takes, for its sinks: its own bag
(``qc_plant.recording``) and the live view's tap (``qc_plant.live_tap``).

The plant holds each message's serialized bytes as they pass, the ones it published or took raw,
and hands them to every sink that takes the topic. A sink says what it ``takes``; of the streams
the plant writes only while someone reads them (``sensors``, ``actuator_applied``, ``/clock``),
what it ``produces`` the plant writes for it alone; and two topics the plant does not otherwise
read, the main job's ``episode_settings`` and an estimating controller's ``state_estimate``, it
subscribes to while a sink takes them.
"""

import time

from rclpy.serialization import serialize_message

from qc_common import topics
from qc_common.qos import SETTINGS_QOS, STREAM_QOS

__all__ = ['SUBSCRIBED_FOR_COPIES', 'TYPES', 'Copies', 'wire_bytes']

_JOINT_STATE, _STRING = topics.JOINT_STATE_TYPE_NAME, 'std_msgs/msg/String'

TYPES = {
    topics.STATE: _JOINT_STATE, topics.ACTUATOR_FORCE: _JOINT_STATE,
    topics.ROAD_PROFILE: _JOINT_STATE, topics.EPISODE_STATUS: _STRING,
    topics.EPISODE_SETTINGS: _STRING, topics.SENSORS: _JOINT_STATE,
    topics.ACTUATOR_APPLIED: _JOINT_STATE, topics.STATE_ESTIMATE: _JOINT_STATE,
    topics.ROAD_LOOKAHEAD: _JOINT_STATE,
    topics.START_EPISODE: _STRING, topics.STOP_EPISODE: _STRING,
    topics.ROAD_REQUEST: _STRING, topics.CLOCK: 'rosgraph_msgs/msg/Clock',
    topics.EPISODE_TRAJECTORY: 'std_msgs/msg/Float64MultiArray',
}
"""The topics the plant can copy (relative names, as the node uses them) and their types."""

SUBSCRIBED_FOR_COPIES = {topics.EPISODE_SETTINGS: SETTINGS_QOS, topics.STATE_ESTIMATE: STREAM_QOS}
"""Topics the plant reads only for a sink, with the QoS asked for. The settings as their
publishers offer them (transient local), as rosbag2 asks: they are announced just before an
episode starts, when a reader may not be matched yet. The estimate volatile: what passes from
now on, never an earlier episode's estimates replayed."""


def wire_bytes(msg) -> bytes:
    """The bytes a reader takes of ``msg``: rclpy's serialization, zero-padded to a multiple
    of 4 as the middleware sends it (a raw reader of the topic gets the padded form)."""
    data = serialize_message(msg)
    return data + b'\0' * (-len(data) % 4)


class Copies:
    """The sinks attached to ``node`` and what they need from it.

    ``sinks`` is empty while none is attached (the loop checks it before any copying);
    ``produced``: the write-only-while-read streams some sink wants written anyway.
    """

    def __init__(self, node, hot_group):
        self.sinks = ()
        self.produced = frozenset()
        self._node, self._hot_group = node, hot_group
        self._subscriptions = {}

    def attach(self, sink):
        self.sinks += (sink,)
        self._update()

    def detach(self, sink):
        """Close ``sink`` (it writes what it holds) and stop feeding it."""
        self.sinks = tuple(s for s in self.sinks if s is not sink)
        self._update()
        sink.close()

    def keep(self, name, data):
        """Hand the serialized bytes of a message on ``name``, sent or taken now, to the
        sinks."""
        log_time = time.time_ns()
        for sink in self.sinks:
            sink.record(name, data, log_time)

    def keep_message(self, name, msg):
        """Hand a message object sent or taken on ``name`` to the sinks that take it."""
        if any(name in sink.takes for sink in self.sinks):
            self.keep(name, wire_bytes(msg))

    def write_pending(self, now=False):
        for sink in self.sinks:
            sink.write_pending(now)

    def _update(self):
        self.produced = frozenset().union(*(sink.produces for sink in self.sinks))
        wanted = {name for sink in self.sinks for name in sink.takes
                  if name in SUBSCRIBED_FOR_COPIES}
        for name in set(self._subscriptions) - wanted:
            self._node.destroy_subscription(self._subscriptions.pop(name))
        for name in wanted - set(self._subscriptions):
            self._subscriptions[name] = self._node.create_subscription(
                _message_class(TYPES[name]), name,
                lambda data, name=name: self.keep(name, data), SUBSCRIBED_FOR_COPIES[name],
                callback_group=self._hot_group, raw=True)


def _message_class(type_name):
    if type_name == _JOINT_STATE:
        return topics.JOINT_STATE_TYPE
    from std_msgs.msg import String
    return String
