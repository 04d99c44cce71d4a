"""``ros2 topic bw``: the bandwidth a topic uses, printed once per second until interrupted.

As ros2topic/verb/bw.py (ros2cli 0.32): the serialized sizes of the last ``--window`` messages
received, over the time from the first of them to now: after ``Subscribed to [TOPIC]``, lines
``6.05 KB/s from 50 messages`` and (tab-indented) ``Message size mean: 0.12 KB min: 0.12 KB max:
0.12 KB``. All four numbers in one unit: B below 1000 B/s, KB (1000 B) below 1000 KB/s, else MB.
"""

import sys

from rclpy.qos import qos_profile_sensor_data

from qc_ros2cli.cli import positive_int
from qc_ros2cli.ros import CliNode, add_node_arguments, discover_topic_type, spin_once
from qc_ros2cli.yaml_msg import get_message

DEFAULT_WINDOW_SIZE = 100
_REPORT_PERIOD = 1.0


def add_parser(verbs):
    """Add the ``bw`` verb."""
    parser = verbs.add_parser(
        'bw', help='Display bandwidth used by topic',
        description='Display bandwidth used by topic')
    parser.add_argument('topic', help='Topic name to monitor for bandwidth utilization')
    parser.add_argument(
        '--window', '-w', type=positive_int, default=DEFAULT_WINDOW_SIZE, metavar='WINDOW',
        help='maximum window size, in # of messages, for calculating rate '
             '(default: %(default)s)')
    add_node_arguments(parser, daemon=False)
    parser.set_defaults(func=main)


def main(args):
    """Wait for the topic (for ever, as ros2cli), then report its bandwidth each second."""
    with CliNode(args) as node:
        msg_type = get_message(
            discover_topic_type(node, args.topic, args.spin_time, wait_forever=True))
        meter = BandwidthMeter(args.window, lambda: node.get_clock().now().nanoseconds)
        node.create_subscription(msg_type, args.topic, meter.add, qos_profile_sensor_data,
                                 raw=True)
        print(f'Subscribed to [{args.topic}]')
        node.create_timer(_REPORT_PERIOD, meter.print_report)
        while True:
            spin_once(node, 0.1)


class BandwidthMeter:
    """Sizes and reception times of the last ``window_size`` serialized messages."""

    def __init__(self, window_size, now_ns):
        self._window_size = window_size
        self._now_ns = now_ns
        self._times = []
        self._sizes = []

    def add(self, data):
        """Record one received message (its serialized bytes)."""
        self._times.append(self._now_ns())
        self._sizes.append(len(data))
        del self._times[:-self._window_size]
        del self._sizes[:-self._window_size]

    def print_report(self):
        """Print the two-line report, once two messages are in the window."""
        report = self.report()
        if report:
            print(report)

    def report(self):
        """The report text, or None (fewer than 2 messages; the clock went back: reset)."""
        if len(self._times) < 2:
            return None
        now = self._now_ns()
        if now <= self._times[0]:
            print('WARNING: time is reset!', file=sys.stderr)
            self._times, self._sizes = [], []
            return None
        total = sum(self._sizes)
        count = len(self._sizes)
        bytes_per_s = total / ((now - self._times[0]) * 1e-9)
        values = (bytes_per_s, total / count, min(self._sizes), max(self._sizes))
        rate, mean, smallest, largest = map(_unit_formatter(bytes_per_s), values)
        return (f'{rate}/s from {count} messages\n'
                f'\tMessage size mean: {mean} min: {smallest} max: {largest}')


def _unit_formatter(bytes_per_s):
    """The formatter of the unit ros2cli picks for this bandwidth (used for every number)."""
    if bytes_per_s < 1000:
        return lambda n: f'{n:.0f} B'
    if bytes_per_s < 1000000:
        return lambda n: f'{n / 1000:.2f} KB'
    return lambda n: f'{n / 1000 / 1000:.2f} MB'
