"""``ros2 topic pub``: publish a message given as YAML, once, N times or until interrupted."""

import time

import yaml

from qc_ros2cli.cli import CliError, nonnegative_float, nonnegative_int, positive_float
from qc_ros2cli.ros import (
    CliNode,
    add_node_arguments,
    add_qos_arguments,
    expand_topic,
    qos_from_args,
    spin_for,
    spin_once,
)
from qc_ros2cli.yaml_msg import get_message, set_message_fields

_DEFAULT_PROFILE = 'default'
#: Seconds ``pub`` spins for discovery before it makes its publisher (ros2cli/node/direct.py's
#: DEFAULT_TIMEOUT): subscriptions found meanwhile match the publisher as it is made, so a
#: ``--once`` to a running node mostly waits with no "Waiting for ..." line at all.
_DEFAULT_SPIN_TIME = 0.5
#: Seconds between two looks at the matched subscriptions (ros2topic/verb/pub.py's
#: DEFAULT_WAIT_TIME), and the looks per "Waiting for ..." line (one a second).
_WAIT_STEP = 0.1
_LOOKS_PER_LINE = 10


def add_parser(verbs):
    """Add the ``pub`` verb."""
    parser = verbs.add_parser(
        'pub', help='Publish a message to a topic', description='Publish a message to a topic')
    parser.add_argument(
        'topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    parser.add_argument(
        'message_type', help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    parser.add_argument(
        'values', nargs='?', default='{}',
        help='Values to fill the message with in YAML format (e.g. "data: Hello World"), '
             'otherwise the message will be published with default values')
    parser.add_argument(
        '-r', '--rate', metavar='N', type=positive_float, default=1.0,
        help='Publishing rate in Hz (default: %(default)s)')
    parser.add_argument(
        '-p', '--print', metavar='N', type=nonnegative_int, default=1,
        help='Only print every N-th published message (default: %(default)s)')
    times = parser.add_mutually_exclusive_group()
    times.add_argument(
        '-1', '--once', action='store_true', help='Publish one message and exit')
    times.add_argument(
        '-t', '--times', type=nonnegative_int, default=0,
        help='Publish this number of times and then exit')
    parser.add_argument(
        '-w', '--wait-matching-subscriptions', type=nonnegative_int, default=None,
        help='Wait until finding the specified number of matching subscriptions. '
             'Defaults to 1 when using "-1"/"--once"/"--times", otherwise defaults to 0.')
    parser.add_argument(
        '--max-wait-time-secs', type=positive_float, default=None,
        help='The maximum time in seconds to wait for matching subscriptions '
             '(default: wait forever)')
    parser.add_argument(
        '--keep-alive', metavar='N', type=positive_float, default=0.1,
        help='Keep publishing node alive for N seconds after the last msg (default: 0.1)')
    parser.add_argument('-n', '--node-name', help='Name of the created publishing node')
    add_qos_arguments(parser, 'publish', _DEFAULT_PROFILE)
    # ros2topic's pub uses ros2cli/node/direct.py's node, never the daemon: its --spin-time
    # and -s, no --no-daemon
    parser.add_argument(
        '--spin-time', type=nonnegative_float, default=_DEFAULT_SPIN_TIME,
        help='Spin time in seconds to wait for discovery (only applies when not using an '
             'already running daemon)')
    add_node_arguments(parser, spin_time=False, daemon=False)
    parser.set_defaults(func=main)


def main(args):
    """Build the message, wait for subscribers if asked, then publish at ``--rate``."""
    msg_type = get_message(args.message_type)
    try:
        values = yaml.safe_load(args.values)
    except yaml.YAMLError as e:
        raise CliError(f'The passed value is not valid YAML: {_one_line(e)}') from None
    if not isinstance(values, dict):
        raise CliError('The passed value needs to be a dictionary in YAML format')
    msg = msg_type()
    stamp_setters = []
    try:
        set_message_fields(msg, values, stamp_setters)
    except (AttributeError, AssertionError, TypeError, ValueError) as e:
        raise CliError(f'Failed to populate field: {e}') from None

    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = 1 if times else 0
    if wait_for == 0 and args.max_wait_time_secs is not None:  # ros2topic/verb/pub.py
        raise CliError('--max-wait-time-secs option is only effective with '
                       '--wait-matching-subscriptions, --once or --times')
    with CliNode(args, node_name=args.node_name) as node:
        spin_for(node, args.spin_time)
        publisher = node.create_publisher(
            msg_type, expand_topic(node, args.topic_name), qos_from_args(args, _DEFAULT_PROFILE))
        _wait_for_subscriptions(node, publisher, wait_for, args.max_wait_time_secs)
        print('publisher: beginning loop')
        _publish_loop(node, publisher, msg, stamp_setters, args, times)
        time.sleep(args.keep_alive)
    return 0


def _wait_for_subscriptions(node, publisher, wanted, max_wait):
    """Wait for ``wanted`` matched subscriptions as ros2topic/verb/pub.py does: a look every
    0.1 s, the line at the first look that finds too few and at every tenth after it. The time
    waited is the sum of the steps, not the clock, so how many lines come before a timeout
    depends on ``max_wait`` alone (1.0 s: two, the sum of ten steps being just below 1.0)."""
    looks = 0
    waited = 0.0
    while publisher.get_subscription_count() < wanted:
        if looks % _LOOKS_PER_LINE == 0:
            print(f'Waiting for at least {wanted} matching subscription(s)...')
        if max_wait is not None and max_wait <= waited:
            # ros2topic/verb/pub.py's words, its typo "subcribers" included
            raise CliError(
                f'Timed out waiting for subscribers: Expected {wanted} subcribers but only '
                f'got {publisher.get_subscription_count()} subscribers')
        looks += 1
        spin_for(node, _WAIT_STEP)  # spinning, not sleeping: a SIGTERM ends the wait
        waited += _WAIT_STEP


def _publish_loop(node, publisher, msg, stamp_setters, args, times):
    """Publish now, then every ``1 / rate`` seconds, ``times`` times (0: forever)."""
    count = 0
    period_ns = int(1e9 / args.rate)
    next_ns = time.monotonic_ns()
    while times == 0 or count < times:
        now_ns = time.monotonic_ns()
        if now_ns < next_ns:
            spin_once(node, (next_ns - now_ns) * 1e-9)
            continue
        stamp = node.get_clock().now().to_msg()
        for set_stamp in stamp_setters:
            set_stamp(stamp)
        count += 1
        if args.print and count % args.print == 0:
            print(f'publishing #{count}: {msg!r}\n')
        publisher.publish(msg)
        next_ns += period_ns


def _one_line(error):
    return ' '.join(str(error).split())
