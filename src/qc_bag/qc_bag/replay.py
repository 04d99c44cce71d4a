"""``replay``: play a bag back with its original timing, like ``ros2 bag play``.

    ros2 run qc_bag replay recordings/run1
    ros2 run qc_bag replay recordings/run1 --topics /road_profile /state --rate 2 --clock

Messages are published as the recorded CDR bytes, unchanged (``publisher.publish(bytes)``), at
their recorded log times relative to the first one played (divided by ``--rate``). Each topic's
publisher offers the bag's QoS where every recorded publisher was reliable (history depth at
least the lock-step streams'), else the lock-step stream QoS (reliable). ``--clock [HZ]``
publishes ``/clock`` with the bag's time at HZ (default 40). Before playing it waits
``--delay`` seconds and, with ``--wait-for-subscribers SEC``, up to SEC for every topic to have
a subscriber; at the end it waits (up to ``--wait-for-all-acked`` ms, default 2000) for reliable
subscribers to acknowledge everything. Exits 0 at the end of the bag or on SIGINT/SIGTERM; a bad
argument or bag exits 2 with one line on stderr. Remapping works as for any node
(``--ros-args -r /state:=/car1/state``).
"""

import itertools
import sys
import time

from qc_bag.bag_cli import ArgumentParser, init_ros, message_class, shutdown_ros
from qc_common.startup import entry_point, finite_option, ros_arguments

__all__ = ['main']

PROG = 'replay'
CLOCK_TOPIC = '/clock'
DEFAULT_CLOCK_HZ = 40.0
SLEEP_CHUNK = 0.05  # longest sleep, so a signal is acted on promptly [s]


MAX_RATE = 1e6
"""Largest playback rate (and /clock frequency) accepted."""
MAX_WAIT_SEC = 1e6
"""Largest offset, delay or wait accepted [s] (about 11 days; a bag's times are nanoseconds)."""


def build_parser(prog=PROG):
    parser = ArgumentParser(prog=prog, description='Play back ROS data from a bag (storage mcap)')
    parser.add_argument('bag_path', help='Bag directory or .mcap file to open')
    parser.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                        help="Storage identifier (only 'mcap').")
    parser.add_argument('-r', '--rate', default=1.0,
                        type=finite_option('--rate', 0.0, MAX_RATE, low_open=True),
                        help='Rate at which to play back messages (default 1.0).')
    parser.add_argument('-l', '--loop', action='store_true',
                        help='Enable loop playback when playing a bag file.')
    parser.add_argument('--topics', nargs='+', default=None, metavar='TOPIC',
                        help='Topics to replay (default: all recorded topics).')
    parser.add_argument('--clock', type=finite_option('--clock', 0.0, MAX_RATE, low_open=True),
                        nargs='?', const=DEFAULT_CLOCK_HZ,
                        default=0.0, metavar='HZ',
                        help='Publish /clock at HZ (default when given: 40) from the bag time.')
    parser.add_argument('--start-offset', type=finite_option('--start-offset', 0.0, MAX_WAIT_SEC),
                        default=0.0, metavar='SEC',
                        help='Start the playback this many seconds into the bag.')
    parser.add_argument('-d', '--delay', type=finite_option('--delay', 0.0, MAX_WAIT_SEC),
                        default=0.0, metavar='SEC',
                        help='Sleep SEC seconds before playing.')
    parser.add_argument('--wait-for-subscribers',
                        type=finite_option('--wait-for-subscribers', 0.0, MAX_WAIT_SEC),
                        default=0.0, metavar='SEC',
                        help='Before playing, wait up to SEC for every topic to have a '
                             'subscriber.')
    parser.add_argument('--wait-for-all-acked', type=int, default=2000, metavar='MS',
                        help='At the end, wait up to MS ms for reliable subscribers to '
                             'acknowledge every message (default 2000; < 0: do not wait).')
    parser.add_argument('--read-ahead-queue-size', type=int, default=1000,
                        help='Accepted for compatibility; ignored.')
    parser.add_argument('--disable-keyboard-controls', action='store_true',
                        help='Accepted for compatibility (there are none).')
    return parser


def _normalise(name):
    return name if name.startswith('/') else '/' + name


def _publisher_qos(topic):
    """The bag's offered QoS where every recorded publisher was reliable, else STREAM_QOS."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from qc_common.qos import STREAM_QOS

    profiles = topic.qos_profiles()
    if not profiles or not all(str(p.get('reliability', '')).lower() == 'reliable'
                               for p in profiles):
        return STREAM_QOS
    latched = all(str(p.get('durability', '')).lower() == 'transient_local' for p in profiles)
    depth = max([int(p.get('depth', 0) or 0) for p in profiles] + [STREAM_QOS.depth])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


@entry_point(PROG)
def main(argv=None):
    """Entry point of ``ros2 run qc_bag replay``; returns the exit status."""
    from qc_bag.bag_reader import open_bag

    full_argv = sys.argv if argv is None else [PROG] + list(argv)
    args = build_parser().parse_args(ros_arguments(full_argv)[1:])
    try:
        bag = open_bag(args.bag_path)
    except ValueError as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    if args.topics is None:
        topics = list(bag.topics)
    else:
        wanted = [_normalise(t) for t in args.topics]
        topics = [t for t in wanted if t in bag.topics]
        if not topics:
            print(f'{PROG}: error: none of the topics {" ".join(wanted)} is in the bag '
                  f'(it has {" ".join(sorted(bag.topics)) or "none"})', file=sys.stderr)
            return 2
    return _run(args, bag, topics, full_argv)


class _Player:
    def __init__(self, node, bag, topics, args, stop):
        self.node = node
        self.bag = bag
        self.args = args
        self.stop = stop
        self.publishers = {}
        log = node.get_logger()
        for name in topics:
            topic = bag.topics[name]
            try:
                msg_type = message_class(topic.type)
            except (AttributeError, ImportError, ValueError) as exc:
                log.warning(f'{name}: type {topic.type} not available ({exc}); not replayed')
                continue
            if topic.serialization_format != 'cdr':
                log.warning(f'{name}: serialization {topic.serialization_format} is not cdr; '
                            'not replayed')
                continue
            self.publishers[name] = node.create_publisher(msg_type, name, _publisher_qos(topic))
        self.clock_pub = None
        if args.clock:
            from rosgraph_msgs.msg import Clock

            from qc_common.qos import STREAM_QOS
            self.clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, STREAM_QOS)
            self._clock_msg = Clock()
        self.published = 0

    def sleep_until(self, deadline):
        """Sleep until ``deadline`` (monotonic) or a stop; False if stopped."""
        while not self.stop:
            left = deadline - time.monotonic()
            if left <= 0:
                return True
            time.sleep(min(left, SLEEP_CHUNK))
        return False

    def wait_for_subscribers(self, timeout):
        deadline = time.monotonic() + timeout
        pubs = list(self.publishers.values())
        while not self.stop and time.monotonic() < deadline:
            if all(p.get_subscription_count() > 0 for p in pubs):
                return True
            time.sleep(0.01)
        return False

    def publish_clock(self, bag_time_ns):
        stamp = self._clock_msg.clock
        stamp.sec, stamp.nanosec = divmod(max(0, int(bag_time_ns)), 1_000_000_000)
        self.clock_pub.publish(self._clock_msg)

    def play_once(self):
        """Play the bag from the start offset to its end; False if stopped."""
        rate = self.args.rate
        first = self.bag.starting_time_ns + int(round(self.args.start_offset * 1e9))
        clock_period = 1.0 / self.args.clock if self.clock_pub is not None else None
        # Open the bag and read up to its first message before the clock starts: opening and
        # seeking take milliseconds, which would otherwise delay the first messages.
        stream = self.bag.messages(topics=list(self.publishers), start_time_ns=first)
        head = next(stream, None)
        if head is None:
            return not self.stop
        wall0 = time.monotonic()

        def bag_now():
            return first + int((time.monotonic() - wall0) * rate * 1e9)

        next_clock = wall0
        for topic, _, log_time, data in itertools.chain((head,), stream):
            target = wall0 + (log_time - first) / 1e9 / rate
            while clock_period is not None and next_clock <= target:
                if not self.sleep_until(next_clock):
                    return False
                self.publish_clock(bag_now())
                next_clock += clock_period
            if not self.sleep_until(target):
                return False
            self.publishers[topic].publish(data)
            self.published += 1
        return not self.stop

    def wait_all_acked(self, timeout_ms):
        from rclpy.duration import Duration
        from rclpy.qos import ReliabilityPolicy

        deadline = time.monotonic() + timeout_ms / 1000.0
        for pub in self.publishers.values():
            if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            left = max(0.0, deadline - time.monotonic())
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.node.get_logger().warning(
                    f'{pub.topic_name}: not every message acknowledged in {timeout_ms:g} ms')


def _run(args, bag, topics, full_argv):
    import rclpy


    stop = init_ros(full_argv)
    node = None
    try:
        node = rclpy.create_node('rosbag2_player')
        player = _Player(node, bag, topics, args, stop)
        if not player.publishers:
            print(f'{PROG}: error: no topic of the bag can be replayed', file=sys.stderr)
            return 2
        log = node.get_logger()
        if args.delay and not player.sleep_until(time.monotonic() + args.delay):
            return 0
        if args.wait_for_subscribers and not player.wait_for_subscribers(
                args.wait_for_subscribers):
            if stop:
                return 0
            log.warning(f'not every topic has a subscriber after {args.wait_for_subscribers:g} s;'
                        ' playing anyway')
        log.info(f'Playing {len(player.publishers)} topics from {bag.path}')
        if bag.truncated:
            log.warning(f'{bag.path} is truncated: {bag.truncation}; playing what it holds')
        while True:
            before = player.published
            if not player.play_once() or not args.loop or player.published == before:
                break
        if args.wait_for_all_acked >= 0 and not stop:
            player.wait_all_acked(args.wait_for_all_acked)
        print(f'{PROG}: published {player.published} messages from {bag.path}', file=sys.stderr)
    except ValueError as exc:  # a bag file unreadable past its header
        print(f'{PROG}: error: {exc}'.splitlines()[0], file=sys.stderr)
        return 2
    finally:
        shutdown_ros(node)
    return 0


if __name__ == '__main__':
    sys.exit(main())
