"""``ros2 run qc_plant plant``: the quarter car, integrated exactly, lock-step, time master.

The node declares the parameters, wires the topics and carries out what its
``EpisodeSupervisor`` (``qc_plant.supervisor``) says; the episode rules live there, what it sends
(its topics, its bag, the live view's tap) in ``qc_plant.outputs``.
"""

import time

from rclpy.node import Node
from std_msgs.msg import String

from qc_common import topics
from qc_common.cdr import decode_expected
from qc_common.node_main import CRITICAL_PATH_POLL_SEC, run_node
from qc_common.params import accept, parameter_values, refuse
from qc_common.qos import EPISODE_QOS, STREAM_QOS
from qc_plant.outputs import PlantOutputs
from qc_plant.plant_parameters import check_change, declare_plant_parameters
from qc_plant.plant_settings import settings_from
from qc_plant.supervisor import (
    Dropped,
    EpisodeBegan,
    EpisodeEnded,
    EpisodeSupervisor,
    PublishLookahead,
    PublishState,
    RequestRoad,
    Resending,
    TrajectoryDone,
)


class PlantNode(Node):
    """Publishes ``state`` and ``/clock``; advances step k once it has the force and the road
    sample for it; starts episodes on ``start_episode`` and reports them on ``episode_status``."""

    def __init__(self, hot_group):
        super().__init__('plant')
        declare_plant_parameters(self)
        reason = check_change(parameter_values(self), ('record_topics', 'record_bag'))
        if reason:
            raise ValueError(reason)
        self._supervisor = EpisodeSupervisor(settings_from(parameter_values(self)))
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._commit_parameters)
        self._road_layout, self._road_frames = topics.road_layout(), {''}
        self._force_layout = topics.actuator_layout()
        self._out = out = PlantOutputs(self, hot_group)
        self._force_sub, self._road_sub = (self.create_subscription(
            topics.JOINT_STATE_TYPE, name, callback, STREAM_QOS, callback_group=hot_group,
            raw=True) for name, callback in ((topics.ACTUATOR_FORCE, self._on_force),
                                             (topics.ROAD_PROFILE, self._on_road)))
        self.create_subscription(String, topics.START_EPISODE, self._on_start, EPISODE_QOS)
        self.create_subscription(String, topics.STOP_EPISODE, self._on_stop, EPISODE_QOS)
        self.create_timer(0.05, lambda: self._act(self._supervisor.tick(
            time.monotonic(), self._peers_connected())))
        self._switch_recording()
        self.create_timer(0.1, self._out.sinks.tend)
        self._actions = {PublishState: out.publish_state,
                         PublishLookahead: out.publish_lookahead, RequestRoad: out.request_road,
                         EpisodeBegan: self._began, EpisodeEnded: self._ended,
                         TrajectoryDone: out.trajectory_done, Dropped: out.dropped,
                         Resending: out.resending}
        s = self._supervisor.settings
        self.get_logger().info(f'plant ready: vehicle {s.preset} {s.vehicle}, dt {s.dt:g} s, '
                               f'duration {s.duration:g} s')

    def _validate_parameters(self, params):
        reason = check_change(parameter_values(self, params), {p.name for p in params})
        return refuse(reason) if reason else accept()

    def _commit_parameters(self, params):
        self._supervisor.settings = settings_from(parameter_values(self))
        names = {p.name for p in params}
        if 'record_bag' in names:
            if self._supervisor.run is None:
                self._switch_recording()
            else:  # a bag holds whole episodes
                self._out.sinks.bag_change_waits = True
                self.get_logger().info('record_bag applies when the episode running ends')
        if names - {'record_bag', 'record_topics'}:
            self.get_logger().info(
                'parameters changed (' + ', '.join(f'{p.name}={p.value}' for p in params
                                                   if not p.name.startswith('record_'))
                + '); they apply from the next episode')

    def _switch_recording(self):
        self._out.sinks.switch_recording(self.get_parameter('record_bag').value,
                                     self.get_parameter('record_topics').value)

    def destroy_node(self):
        self._out.sinks.close()
        super().destroy_node()

    def _peers_connected(self) -> bool:
        # Matched in both directions, so no message of the first steps is lost to discovery.
        # A controller reads state, or (with an estimator) sensors. Read at every tick and
        # start, as is whether the next episode keeps its trajectory.
        out = self._out
        self._supervisor.collect_trajectories = out.trajectory_wanted()
        return (self._force_sub.get_publisher_count() >= 1
                and self._road_sub.get_publisher_count() >= 1
                and (out.state_pub.get_subscription_count() >= 1
                     or out.sensors_pub.get_subscription_count() >= 1)
                and out.road_request_pub.get_subscription_count() >= 1)

    # messages and time in: the supervisor decides
    def _on_start(self, msg):
        self._out.keep_message(topics.START_EPISODE, msg)
        self._act(self._supervisor.on_start(msg.data.strip(), time.monotonic(),
                                            self._peers_connected()))

    def _on_stop(self, msg):
        self._out.keep_message(topics.STOP_EPISODE, msg)
        self._act(self._supervisor.on_stop(msg.data.strip(), time.monotonic()))

    def _on_road(self, data):
        self._out.keep(topics.ROAD_PROFILE, data)
        fields, reason = decode_expected(self._road_layout, data, 'road_profile',
                                         self._road_frames)
        if fields is None:
            return self._out.dropped(Dropped(reason))
        stamp, (height,), (rate,), _ = fields
        self._act(self._supervisor.on_road(stamp, height, rate, time.monotonic()))

    def _on_force(self, data):
        self._out.keep(topics.ACTUATOR_FORCE, data)
        fields, reason = decode_expected(self._force_layout, data, 'actuator_force')
        if fields is None:
            return self._out.dropped(Dropped(reason))
        self._act(self._supervisor.on_force(fields[0], fields[3][0], time.monotonic()))

    def next_alarm(self):  # a step held for real-time pacing: the spinner waits for it
        return self._supervisor.next_alarm()

    def on_alarm(self):
        self._act(self._supervisor.on_alarm(time.monotonic()))

    def _act(self, actions):
        for action in actions:
            self._actions[type(action)](action)

    def _began(self, action):  # this episode's road samples carry its id
        self._road_layout = topics.road_layout(action.started.episode_id)
        self._road_frames = {'', action.started.episode_id}
        self._out.began(action)

    def _ended(self, action):
        self._out.ended(action)
        if self._out.sinks.bag_change_waits:
            self._switch_recording()


def main(args=None):
    return run_node(PlantNode, args, poll_sec=CRITICAL_PATH_POLL_SEC,
                    declare=declare_plant_parameters)


if __name__ == '__main__':
    raise SystemExit(main())
