"""``ros2 run qc_road road``: publishes the road height under the wheel, lock-step with the plant.

The plant needs the sample for t_{k+1} to integrate step k, and asks for samples ahead of time on
``road_request`` (up to step n of episode E, sample time dt). The road answers with every sample
not yet sent, stamped t_j = j dt and tagged with E's id in ``frame_id``, in order; a new episode
starts over from t_0 with the road parameters as they are then (so parameter changes apply from
the next episode).
"""

from rclpy.node import Node
from std_msgs.msg import String

from qc_common import topics
from qc_common.episode import parse_road_request
from qc_common.node_main import run_node
from qc_common.params import accept, declare, refuse
from qc_common.qos import EPISODE_QOS, STREAM_PUBLISHER_QOS
from qc_road.profiles import PROFILES, RoadProfile

_FIELDS = ('profile', 'amplitude', 'start_time', 'length', 'frequency')

MAX_BURST = 4096
"""Most samples sent for one request (a bound on a runaway request)."""


class RoadNode(Node):
    """Answers the plant's ``road_request`` with ``road_profile`` samples."""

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
        self._road = self._profile()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._commit)

        self._layout = topics.road_layout()
        self._episode = None      # id of the episode being served
        self._episode_road = None
        self._dt_ns = 0
        self._next_step = 0       # the step of the next sample to send
        self._pub = self.create_publisher(topics.JOINT_STATE_TYPE, topics.ROAD_PROFILE,
                                          STREAM_PUBLISHER_QOS)
        self.create_subscription(String, topics.ROAD_REQUEST, self._on_request, EPISODE_QOS)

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

    def _on_request(self, msg):
        try:
            request = parse_road_request(msg.data)
        except ValueError as exc:
            self.get_logger().warning(f'dropped {exc}', throttle_duration_sec=1.0)
            return
        if request.episode_id != self._episode:
            self._episode, self._episode_road = request.episode_id, self._road
            self._layout = topics.road_layout(request.episode_id)
            self._dt_ns = request.dt_ns
            self._next_step = 0
        if request.until_step - self._next_step >= MAX_BURST:
            self.get_logger().warning(
                f'road request for steps {self._next_step}..{request.until_step} cut to '
                f'{MAX_BURST} samples', throttle_duration_sec=1.0)
        until = min(request.until_step, self._next_step + MAX_BURST - 1)
        steps = range(self._next_step, until + 1)
        if not steps:
            return
        stamps = [k * self._dt_ns for k in steps]
        heights, rates = self._episode_road.sample([stamp * 1e-9 for stamp in stamps])
        for stamp, height, rate in zip(stamps, heights.tolist(), rates.tolist()):
            self._pub.publish(self._layout.encode(stamp, (height,), (rate,)))
        self._next_step = until + 1


def main(args=None):
    return run_node(RoadNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
