"""What the plant sends: its topics, written as the supervisor's actions say, and a copy of
each message (and of each one it takes) for its sinks (``qc_plant.sinks``).

The streams nobody needs are not written: ``sensors``, ``actuator_applied`` and ``/clock`` are
DDS writes on the loop's critical path, so each goes out only while someone reads it or a sink
produces it; ``episode_trajectory`` is kept only for an episode that starts while it is read,
and not beyond ``qc_plant.trajectory.MAX_TRAJECTORY_ROWS`` states (a warning at its start).
"""

from std_msgs.msg import String

from qc_common import rclpy_private, topics
from qc_common.cdr import encode_time
from qc_common.episode import Outcome
from qc_common.qos import (
    EPISODE_QOS,
    STATUS_PUBLISHER_QOS,
    STREAM_PUBLISHER_QOS,
    STREAM_QOS,
    TRAJECTORY_QOS,
)
from qc_common.trajectory_msg import TRAJECTORY_TYPE, trajectory_message
from qc_plant.sinks import PlantSinks

__all__ = ['PlantOutputs']


class PlantOutputs:
    """The publishers of ``node`` and its sinks; one method per action of the supervisor."""

    def __init__(self, node, hot_group):
        self._log = node.get_logger()
        self.sinks = PlantSinks(node, hot_group)
        self._copies = self.sinks.copies
        self._state_layout, self._applied_layout = (topics.state_layout(),
                                                    topics.actuator_layout())
        self._sensors_layout = topics.sensors_layout()

        def publisher(kind, name, qos):
            return node.create_publisher(kind, name, qos)
        joint_state = topics.JOINT_STATE_TYPE
        self.state_pub = publisher(joint_state, topics.STATE, STREAM_PUBLISHER_QOS)
        self.sensors_pub = publisher(joint_state, topics.SENSORS, STREAM_PUBLISHER_QOS)
        self._applied_pub = publisher(joint_state, topics.ACTUATOR_APPLIED, STREAM_PUBLISHER_QOS)
        self._lookahead_pub = publisher(joint_state, topics.ROAD_LOOKAHEAD, STREAM_PUBLISHER_QOS)
        self._lookahead_layout = topics.lookahead_layout(0)
        self._clock_pub = publisher(topics.CLOCK_TYPE, topics.CLOCK, STREAM_QOS)
        self._status_pub = publisher(String, topics.EPISODE_STATUS, STATUS_PUBLISHER_QOS)
        self.road_request_pub = publisher(String, topics.ROAD_REQUEST, EPISODE_QOS)
        self._trajectory_pub = publisher(TRAJECTORY_TYPE, topics.EPISODE_TRAJECTORY,
                                         TRAJECTORY_QOS)
        # what every step calls, without the publishers' Python layer (rclpy_private)
        self._publish_state = rclpy_private.raw_publish(self.state_pub)
        self._publish_lookahead = rclpy_private.raw_publish(self._lookahead_pub)
        self._readers = {pub: rclpy_private.subscription_count(pub)
                         for pub in (self._applied_pub, self.sensors_pub, self._clock_pub)}
        self._raw = {pub: rclpy_private.raw_publish(pub) for pub in self._readers}

    def keep(self, name, data):
        """Copy the serialized bytes of a message the plant took on ``name``."""
        if self._copies.sinks:
            self._copies.keep(name, data)

    def keep_message(self, name, msg):
        if self._copies.sinks:
            self._copies.keep_message(name, msg)

    def trajectory_wanted(self) -> bool:
        """Whether an episode starting now should keep its trajectory."""
        return (self._trajectory_pub.get_subscription_count() > 0
                or topics.EPISODE_TRAJECTORY in self._copies.produced)

    def publish_state(self, action):
        # sensors and the applied force go first: an estimating controller answers on them
        # (the sensors are computed only when written)
        copies, stamp_ns, readers_of = self._copies, action.stamp_ns, self._readers
        readers = readers_of[self._applied_pub]()
        if readers or topics.ACTUATOR_APPLIED in copies.produced:
            self._send(self._applied_pub, readers, topics.ACTUATOR_APPLIED,
                       self._applied_layout.encode(stamp_ns, effort=(action.applied_force,)))
        readers = readers_of[self.sensors_pub]()
        if readers or topics.SENSORS in copies.produced:
            self._send(self.sensors_pub, readers, topics.SENSORS,
                       self._sensors_layout.encode(stamp_ns, action.read_sensors()))
        if action.lookahead is not None:  # before the state: the controller answers on both
            self.publish_lookahead(action)
        state = self._state_layout.encode(stamp_ns, action.positions, action.velocities)
        self._publish_state(state)
        # a late subscriber of /clock gets the next step's
        readers = readers_of[self._clock_pub]()
        if readers or topics.CLOCK in copies.produced:
            self._send(self._clock_pub, readers, topics.CLOCK, encode_time(stamp_ns))
        if copies.sinks:
            # the step's messages are out: the copies go out while the controller answers
            copies.keep(topics.STATE, state)
            copies.write_pending()

    def publish_lookahead(self, action):
        """``road_lookahead`` of the step stamped ``action.stamp_ns``."""
        heights, rates = action.lookahead
        if len(self._lookahead_layout.names) != len(heights):
            self._lookahead_layout = topics.lookahead_layout(len(heights))
        shown = self._lookahead_layout.encode_arrays(action.stamp_ns, heights, rates)
        self._publish_lookahead(shown)
        if self._copies.sinks:
            self._copies.keep(topics.ROAD_LOOKAHEAD, shown)

    def _send(self, publisher, readers, name, data):
        """Publish serialized ``data`` on ``name`` if it has ``readers``; copy it."""
        if readers:
            self._raw[publisher](data)
        if self._copies.sinks:
            self._copies.keep(name, data)

    def _publish(self, publisher, name, msg):
        """Publish ``msg`` (serialized bytes or a message) on ``name``; copy it."""
        publisher.publish(msg)
        if self._copies.sinks:
            if isinstance(msg, bytes):
                self._copies.keep(name, msg)
            else:
                self._copies.keep_message(name, msg)

    def request_road(self, action):
        self._publish(self.road_request_pub, topics.ROAD_REQUEST,
                      String(data=action.request.to_json()))

    def began(self, action):
        self.sinks.follow_tap()  # a viewer that came just before sees the episode from its start
        self._publish(self._clock_pub, topics.CLOCK, encode_time(0))
        self._publish(self._status_pub, topics.EPISODE_STATUS,
                      String(data=action.started.to_json()))
        self._log.info(_started_text(action.started, action.settings))
        if action.trajectory_not_kept:  # a reader waits for it: say why none comes, at once
            self._log.warning(f'episode {action.started.episode!r}: '
                              f'{action.trajectory_not_kept}')

    def ended(self, action):
        report = action.report
        self._publish(self._status_pub, topics.EPISODE_STATUS, String(data=report.to_json()))
        self._copies.write_pending(now=True)
        if report.outcome is Outcome.DONE:  # one severity per call site (rclpy's rule)
            self._log.info(_finished_text(report))
        else:
            self._log.warning(_finished_text(report))

    def trajectory_done(self, action):
        trajectory = action.trajectory
        self._publish(self._trajectory_pub, topics.EPISODE_TRAJECTORY,
                      trajectory_message(trajectory.episode, trajectory.array()))

    def dropped(self, action):
        self._log.warning(f'dropped {action.reason}', throttle_duration_sec=1.0)

    def resending(self, action):  # a peer matched late may have missed step 0
        self._log.warning(f'no answer to step 0 after {action.stalled_sec:.1f} s; '
                          'sending the road request and state 0 again')


def _started_text(started, settings) -> str:
    realistic = settings.realistic_text()
    return (f'episode {started.episode!r} started ({settings.steps or "unlimited"} steps)'
            + ('' if settings.road_input == 'displacement' else
               f'; the road is a force input ({settings.road_force_gain:g} N per unit), not a '
               'displacement under the tyre')
            + (f'; realistic: {realistic}' if realistic else ''))


def _finished_text(report) -> str:
    return (f'episode {report.episode!r} finished: {report.outcome.value} after '
            f'{report.steps} steps in {report.wall_time:.2f} s'
            + (f', {report.time_airborne:.4f} s airborne' if report.time_airborne else '')
            + (f' ({report.reason})' if report.reason else ''))
