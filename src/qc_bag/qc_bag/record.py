"""``record``: record topics into a rosbag2 bag (storage ``mcap``), like ``ros2 bag record``.

    ros2 run qc_bag record state road_profile actuator_force -o recordings/run1
    ros2 run qc_bag record -a --use-sim-time

Subscribes with ``raw=True`` (the CDR bytes are written unchanged) as soon as a topic has a
publisher (so its type and offered QoS are known), asking for what every publisher offers
(reliable if all are, transient local if all are) with the lock-step streams' depth. Message
receive times are the log (and publish) times. The node is spun by a LockstepSpinner with the
subscriptions in its hot group. Log and publish times are the middleware's receive and source
timestamps of each message (with ``--use-sim-time``, the sim time it was taken at), so the
recorder may take messages in batches: after taking any, it lets more gather for ``BATCH_SEC``
rather than waking for each. SIGINT or SIGTERM: takes what is still queued, closes the MCAP file
with its summary, writes ``metadata.yaml`` and exits 0. A bad argument exits 2 with one line on
stderr.
"""

import datetime
import os
import shlex
import sys
import time

from qc_bag.bag_cli import ArgumentParser, init_ros, message_class, shutdown_ros
from qc_common.startup import (
    entry_point,
    finite_option,
    input_file_problem,
    int_option,
    ros_arguments,
)

__all__ = ['RECORDER_READY', 'main']

RECORDER_READY = 'All topics matched with their publishers'
"""What ``record`` prints once every topic it was given has a publisher matched."""
PROG = 'record'
BATCH_SEC = 0.02  # well inside the lock-step streams' reader depth at any loop rate here


def build_parser(prog=PROG):
    parser = ArgumentParser(prog=prog, description='Record ROS data to a bag (storage mcap)')
    parser.add_argument('topics', nargs='*', default=[], metavar='topics',
                        help='List of topics to record.')
    parser.add_argument('-a', '--all', action='store_true',
                        help='Record all topics (hidden ones too with --include-hidden-topics); '
                             'topics appearing later are added when discovered.')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='With -a, also record hidden topics.')
    parser.add_argument('-o', '--output', default=None,
                        help='Destination of the bagfile to create (default: '
                             'recordings/rosbag2_YYYY_MM_DD-HH_MM_SS).')
    parser.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                        help="Storage identifier (only 'mcap').")
    parser.add_argument('--use-sim-time', action='store_true',
                        help='Use simulation time (/clock) for message timestamps.')
    parser.add_argument('--polling-interval', type=int_option('--polling-interval', 1, 3_600_000),
                        default=100, metavar='MS',
                        help='Time in ms between checks for new topics (default 100).')
    parser.add_argument('--custom-data', nargs='*', default=[], metavar='KEY=VALUE',
                        help='Store KEY=VALUE pairs in metadata.yaml custom_data.')
    parser.add_argument('--compression', default='zstd', choices=['zstd', 'lz4', 'none'],
                        help='MCAP chunk compression (default zstd).')
    parser.add_argument('--flush-period', default=0.5, metavar='SEC',
                        type=finite_option('--flush-period', 0.0, 3600.0, low_open=True),
                        help='End the MCAP chunk at least this often (default 0.5 s).')
    parser.add_argument('--qos-profile-overrides-path', default=None, metavar='FILE',
                        help='YAML of the QoS to ask for per topic, as rosbag2 takes it '
                             '({topic: {durability: volatile, ...}}).')
    return parser


_QOS_CHOICES = {'history': ('keep_last', 'keep_all'),
                'reliability': ('reliable', 'best_effort'),
                'durability': ('volatile', 'transient_local')}


MAX_QOS_OVERRIDES_BYTES = 2 ** 20
"""Largest QoS overrides file read (one is a few lines per topic)."""


def load_qos_overrides(path) -> dict:
    """``{topic: {policy: value}}`` from a rosbag2 QoS overrides file; ValueError naming what
    is wrong."""
    import yaml

    problem = input_file_problem(path, MAX_QOS_OVERRIDES_BYTES)
    if problem and os.path.exists(path):  # a missing one: open() below names it
        raise ValueError(f'--qos-profile-overrides-path {path!r} {problem}')
    try:
        with open(path, encoding='utf-8') as f:
            overrides = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f'--qos-profile-overrides-path {path!r}: {exc}') from None
    if not isinstance(overrides, dict):
        raise ValueError(f'--qos-profile-overrides-path {path!r}: expected topic: {{...}}')
    for topic, policies in overrides.items():
        if not isinstance(policies, dict):
            raise ValueError(f'QoS override of {topic!r} must be a mapping, got {policies!r}')
        for policy, value in policies.items():
            if policy == 'depth':
                if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                    raise ValueError(f'QoS override {topic}: depth = {value!r} must be >= 1')
            elif policy not in _QOS_CHOICES:
                raise ValueError(f'QoS override {topic}: {policy!r} is not supported; '
                                 f'supported: depth, {", ".join(_QOS_CHOICES)}')
            elif str(value).lower() not in _QOS_CHOICES[policy]:
                raise ValueError(f'QoS override {topic}: {policy} = {value!r} is not allowed; '
                                 f'allowed: {", ".join(_QOS_CHOICES[policy])}')
    return overrides


def _default_output():
    stamp = datetime.datetime.now().strftime('%Y_%m_%d-%H_%M_%S')
    return os.path.join('recordings', f'rosbag2_{stamp}')


def _hidden(name):
    return any(token.startswith('_') for token in name.split('/'))


def _offered_profiles(endpoints):
    from qc_bag.node_recorder import offered_profile

    return [offered_profile(info.qos_profile) for info in endpoints]


def _request_qos(endpoints, override=None):
    """What rosbag2 asks for: reliable / transient local only if every publisher offers it,
    then the topic's ``override`` (``load_qos_overrides``)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from qc_common.qos import STREAM_QOS

    reliable = all(e.qos_profile.reliability == ReliabilityPolicy.RELIABLE for e in endpoints)
    latched = all(e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for e in endpoints)
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=STREAM_QOS.depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    policies = {'history': HistoryPolicy, 'reliability': ReliabilityPolicy,
                'durability': DurabilityPolicy}
    for policy, value in (override or {}).items():
        setattr(profile, policy,
                value if policy == 'depth' else policies[policy][str(value).upper()])
    return profile


class Recorder:
    """The recorder node's logic: discover topics, subscribe raw, write every message."""

    def __init__(self, node, spinner, writer, topics, record_all, include_hidden,
                 use_sim_time, polling_interval_sec, qos_overrides=None):
        self.node = node
        self.qos_overrides = qos_overrides or {}
        self.spinner = spinner
        self.writer = writer
        self.wanted = list(topics)
        self.record_all = record_all
        self.include_hidden = include_hidden
        self.use_sim_time = use_sim_time
        self.subscriptions = {}
        self._pending = []  # (log time, publish time, topic, data) taken, not yet written
        self._warned = set()
        self._matched = False
        self._clock = node.get_clock()
        self.discover()
        node.create_timer(polling_interval_sec, self.discover)
        node.create_timer(min(0.25, writer.flush_period / 2), writer.flush_if_due)

    def discover(self):
        """Subscribe to every wanted topic that now has a publisher."""
        known = dict(self.node.get_topic_names_and_types())
        if self.record_all:
            names = [n for n in known if self.include_hidden or not _hidden(n)]
        else:
            names = [n for n in self.wanted if n in known]
        for name in names:
            if name in self.subscriptions:
                continue
            endpoints = self.node.get_publishers_info_by_topic(name)
            if not endpoints:
                continue
            types = sorted({e.topic_type for e in endpoints})
            if len(types) != 1:
                self._warn_once(name, f'{name}: publishers disagree on the type ({types}); '
                                      'not recorded')
                continue
            self._subscribe(name, types[0], endpoints)
        self._report_matched()

    def _report_matched(self):
        # Matching lags discovery (up to seconds here): say once when every named topic's
        # subscription is matched with a publisher, so a caller knows nothing is being missed.
        if self._matched or self.record_all or len(self.subscriptions) < len(self.wanted):
            return
        if all(sub.get_publisher_count() >= 1 for sub in self.subscriptions.values()):
            self._matched = True
            self.node.get_logger().info(f'{RECORDER_READY}: {", ".join(self.wanted)}')

    def _warn_once(self, key, text):
        if key not in self._warned:
            self._warned.add(key)
            self.node.get_logger().warning(text)

    def _subscribe(self, name, type_name, endpoints):
        from qc_bag.bag_writer import BagWriterError

        try:
            msg_type = message_class(type_name)
        except (AttributeError, ImportError, ValueError) as exc:
            self._warn_once(name, f'{name}: type {type_name} not available ({exc}); not recorded')
            return
        try:
            self.writer.add_topic(name, type_name, _offered_profiles(endpoints))
        except BagWriterError as exc:
            self._warn_once(name, f'{name}: {exc}; not recorded')
            return
        pending, clock, sim_time = self._pending, self._clock, self.use_sim_time

        def on_message(data, info, topic=name):
            if sim_time:
                now = clock.now().nanoseconds
                pending.append((now, now, topic, data))
            else:
                pending.append((info['received_timestamp'], info['source_timestamp'], topic,
                                data))

        self.subscriptions[name] = self.node.create_subscription(
            msg_type, name, on_message, _request_qos(endpoints, self.qos_overrides.get(name)),
            callback_group=self.spinner.hot_group, raw=True)
        self.node.get_logger().info(f'Subscribed to topic {name}')

    def take(self, timeout_sec) -> int:
        """Take what has arrived (waiting up to ``timeout_sec`` for something) and write it in
        order of arrival (a batch holds several topics); return how many were written."""
        self.spinner.spin_some(timeout_sec)
        batch = sorted(self._pending, key=lambda m: m[0])
        self._pending.clear()
        for log_time, publish_time, topic, data in batch:
            self.writer.write(topic, data, log_time, publish_time)
        return len(batch)


def _parse_custom(pairs):
    custom = {}
    for pair in pairs:
        key, sep, value = pair.partition('=')
        if not sep or not key:
            raise ValueError(f'--custom-data expects KEY=VALUE, got {pair!r}')
        custom[key] = value
    return custom


@entry_point(PROG)
def main(argv=None):
    """Entry point of ``ros2 run qc_bag record``; returns the exit status."""
    full_argv = sys.argv if argv is None else [PROG] + list(argv)
    args_only = ros_arguments(full_argv)[1:]
    parser = build_parser()
    args = parser.parse_args(args_only)
    if not args.topics and not args.all:
        parser.error('no topics given: name topics to record or use -a/--all')
    if args.topics and args.all:
        parser.error('give either topics or -a/--all, not both')
    try:
        custom = _parse_custom(args.custom_data)
        overrides = (load_qos_overrides(args.qos_profile_overrides_path)
                     if args.qos_profile_overrides_path else {})
    except ValueError as exc:
        parser.error(str(exc))
    return _run(args, custom, overrides, full_argv)


def _run(args, custom, qos_overrides, full_argv):
    import rclpy
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.executors import ExternalShutdownException
    from rclpy.parameter import Parameter

    from qc_bag.bag_writer import BagWriter, BagWriterError
    from qc_common.rclpy_private import RCLError
    from qc_common.spin import make_hot_group, spinner_for

    stop = init_ros(full_argv)
    node = spinner = writer = failure = None
    try:
        overrides = [Parameter('use_sim_time', value=True)] if args.use_sim_time else []
        node = rclpy.create_node('rosbag2_recorder', parameter_overrides=overrides)
        try:
            topics = [node.resolve_topic_name(t) for t in args.topics]
        except (InvalidTopicNameException, RCLError) as exc:
            reason = str(exc).split(', at ')[0]
            print(f'{PROG}: error: invalid topic name: {reason}'.splitlines()[0],
                  file=sys.stderr)
            return 2
        output = args.output or _default_output()
        custom = {
            'qc.record.command_line': shlex.join(full_argv),
            'qc.record.topics': ' '.join(topics) if topics else '(all)',
            'qc.record.use_sim_time': str(bool(args.use_sim_time)).lower(),
            'qc.record.started': datetime.datetime.now(datetime.timezone.utc).isoformat(),
            **custom}
        try:
            writer = BagWriter(output, compression=args.compression,
                               flush_period=args.flush_period, custom_data=custom)
        except BagWriterError as exc:
            print(f'{PROG}: error: {exc}', file=sys.stderr)
            return 2
        hot_group = make_hot_group()
        spinner = spinner_for(node, hot_group, message_info=True)
        recorder = Recorder(node, spinner, writer, topics, args.all, args.include_hidden_topics,
                            args.use_sim_time, args.polling_interval / 1000.0, qos_overrides)
        node.get_logger().info(f'Recording to {writer.path}')
        while not stop:
            if recorder.take(0.05):
                time.sleep(BATCH_SEC)
        # Take what is already queued before closing, until nothing comes for 0.2 s (max 3 s).
        deadline = time.monotonic() + 3.0
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < 0.2:
            if recorder.take(0.02):
                quiet_since = time.monotonic()
        del recorder
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (OSError, BagWriterError) as exc:  # a write failed: a full disk, a lost device
        failure = exc
    finally:
        if writer is not None:
            try:
                writer.close()
            except (OSError, BagWriterError) as exc:  # the file is closed all the same
                failure = failure or exc
            if failure is None:
                print(f'{PROG}: wrote {writer.message_count} messages to {writer.path}',
                      file=sys.stderr)
        shutdown_ros(node, spinner)
    if failure is not None:
        reason = getattr(failure, 'strerror', None) or failure
        print(f'{PROG}: error: writing {writer.path} failed ({reason}) after '
              f'{writer.message_count} messages; what reached the file before is kept '
              '(ros2 bag reindex makes it readable)', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
