"""``ros2 run qc_road road``: publishes the road height under the wheel, lock-step with the plant.

The plant needs the sample for t_{k+1} to integrate step k, and asks for samples ahead of time on
``road_request`` (up to step n of episode E, sample time dt). The road answers with every sample
not yet sent, stamped t_j = j dt and tagged with E's id in ``frame_id``, in order; a new episode
starts over from t_0 with the road parameters as they are then (so parameter changes apply from
the next episode).
"""

from rclpy.node import Node
from std_msgs.msg import String

from qc_common import rclpy_private, topics
from qc_common.episode import parse_road_request
from qc_common.node_main import run_node
from qc_common.params import accept, parameter_values, refuse
from qc_common.qos import EPISODE_QOS, STREAM_PUBLISHER_QOS
from qc_road.profiles import RoadProfile
from qc_road.road_parameters import declare_road_parameters, road_from_parameters

MAX_BURST = 4096
"""Most samples sent for one request (a bound on a runaway request)."""


class RoadNode(Node):
    """Answers the plant's ``road_request`` with ``road_profile`` samples."""

    def __init__(self, hot_group):
        super().__init__('road')
        declare_road_parameters(self)
        self._road = self._profile()
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._commit)

        self._layout = topics.road_layout()
        self._episode = None      # id of the episode being served
        self._episode_road = None
        self._dt_ns = 0
        self._next_step = 0       # the step of the next sample to send
        # a burst of samples per request, written on the two cores plant and controller poll
        # on: without the publisher's Python layer, as the plant writes its state
        self._publish = rclpy_private.raw_publish(self.create_publisher(
            topics.JOINT_STATE_TYPE, topics.ROAD_PROFILE, STREAM_PUBLISHER_QOS))
        self.create_subscription(String, topics.ROAD_REQUEST, self._on_request, EPISODE_QOS)

    def _profile(self, changes=()) -> RoadProfile:
        return road_from_parameters(parameter_values(self, changes))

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
        publish, encode = self._publish, self._layout.encode
        for stamp, height, rate in zip(stamps, heights.tolist(), rates.tolist()):
            publish(encode(stamp, (height,), (rate,)))
        self._next_step = until + 1


def main(args=None):
    return run_node(RoadNode, args, declare=declare_road_parameters)


if __name__ == '__main__':
    raise SystemExit(main())
