"""``ros2 run qc_road road``: publishes the road height under the wheel, lock-step with the plant.

The plant needs the sample for t_{k+1} to integrate step k. The road previews: on an episode's
start it publishes the samples for t_0 .. t_P (P = ``preview_steps``), and on each ``state``
stamped t_k the one for t_{k+1+P}, so the plant rarely waits for the road (the loop's critical
path is then plant - controller - plant). Road parameters apply from the next episode.
"""

from rclpy.node import Node
from std_msgs.msg import String

from qc_common import topics
from qc_common.cdr import read_stamp_ns
from qc_common.episode import EpisodeStarted, parse_status
from qc_common.node_main import run_node
from qc_common.params import accept, declare, refuse
from qc_common.qos import EPISODE_QOS, STREAM_QOS
from qc_road.profiles import PROFILES, RoadProfile

_FIELDS = ('profile', 'amplitude', 'start_time', 'length', 'frequency')


class RoadNode(Node):
    """Answers the plant's episode start and each ``state`` with the next ``road_profile``."""

    def __init__(self, hot_group):
        super().__init__('road')
        default = RoadProfile()
        declare(self, 'profile', default.profile, 'road profile', choices=PROFILES)
        declare(self, 'amplitude', default.amplitude,
                'height of the step, bump or sine [m]', -1.0, 1.0)
        declare(self, 'start_time', default.start_time,
                'sim time the wheel meets the feature [s]', 0.0, 1e6)
        declare(self, 'length', default.length, 'time the wheel takes over the bump [s]',
                1e-3, 100.0)
        declare(self, 'frequency', default.frequency, 'frequency of the rough road [Hz]',
                0.0, 1000.0)
        declare(self, 'preview_steps', 16,
                'samples sent ahead of the plant; 1 sends each just in time', 1, 512)
        self._road = self._profile()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._commit)

        self._layout = topics.road_layout()
        self._episode_road = None
        self._dt_ns = 0
        self._ahead_ns = 0
        self._pub = self.create_publisher(topics.JOINT_STATE_TYPE, topics.ROAD_PROFILE,
                                          STREAM_QOS)
        self.create_subscription(topics.JOINT_STATE_TYPE, topics.STATE, self._on_state,
                                 STREAM_QOS, callback_group=hot_group, raw=True)
        self.create_subscription(String, topics.EPISODE_STATUS, self._on_status, EPISODE_QOS)

    def _profile(self, changes=()) -> RoadProfile:
        values = {name: self.get_parameter(name).value for name in _FIELDS}
        values.update({p.name: p.value for p in changes if p.name in _FIELDS})
        return RoadProfile(**values)

    def _validate(self, params):
        try:
            self._profile(params)
        except (ValueError, TypeError) as exc:
            return refuse(str(exc))
        return accept()

    def _commit(self, params):
        self._road = self._profile()
        self.get_logger().info(f'road now {self._road}; it applies from the next episode')

    def _on_status(self, msg):
        try:
            status = parse_status(msg.data)
        except ValueError as exc:
            self.get_logger().warning(f'dropped episode status: {exc}', throttle_duration_sec=1.0)
            return
        if isinstance(status, EpisodeStarted):
            self._episode_road = self._road
            self._dt_ns = round(status.dt * 1e9)
            self._ahead_ns = self.get_parameter('preview_steps').value * self._dt_ns
            for k in range(self.get_parameter('preview_steps').value + 1):
                self._publish(k * self._dt_ns)

    def _on_state(self, data):
        if self._episode_road is None:
            return
        try:
            stamp = read_stamp_ns(data)
        except ValueError as exc:
            self.get_logger().warning(f'dropped state: {exc}', throttle_duration_sec=1.0)
            return
        self._publish(stamp + self._dt_ns + self._ahead_ns)

    def _publish(self, stamp_ns):
        height, rate = self._episode_road.sample(stamp_ns * 1e-9)
        self._pub.publish(self._layout.encode(stamp_ns, (height,), (rate,)))


def main(args=None):
    return run_node(RoadNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
