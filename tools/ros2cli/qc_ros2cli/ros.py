"""The command's own rclpy node, graph queries and QoS options.

There is no daemon: every command starts a hidden node (``_ros2cli_<pid>``), lets discovery run
and reads the graph itself. Waits are bounded and poll the graph. Signals end them as in ros2cli:
SIGINT as ``KeyboardInterrupt`` (rclpy chains Python's handler), SIGTERM as rclpy's
``ExternalShutdownException`` (rclpy only shuts the context down); ``main`` turns each into
ros2cli's exit status.
"""

import copy
import os
import time

import rclpy
from rclpy.exceptions import InvalidTopicNameException
from rclpy.executors import ExternalShutdownException
from rclpy.expand_topic_name import expand_topic_name
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.parameter import Parameter
from rclpy.qos import (
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSPresetProfiles,
    QoSReliabilityPolicy,
)
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rclpy.validate_full_topic_name import validate_full_topic_name

from qc_ros2cli.cli import CliError, EnvironmentRefused, nonnegative_int, positive_float

#: Seconds a listing command spins before it reads the graph (ros2cli's ``--spin-time``).
#: Without a daemon the graph is discovered afresh by every command. With Fast DDS on localhost
#: a peer shows up either within ~0.1 s or (often) only with its next periodic discovery
#: message, up to 3 s later: a listing is complete only after one such period.
DEFAULT_SPIN_TIME = 3.2
#: Seconds a command waits for the node or topic it names to show up.
DEFAULT_TIMEOUT = 10.0
_POLL = 0.05


def add_node_arguments(parser, spin_time=True, daemon=True):
    """Add the options ros2cli gives every command that talks to the graph.

    ``daemon=False``: only ros2cli/node/direct.py's ``--spin-time`` and ``-s`` (verbs that never
    use ros2cli's daemon, e.g. ``topic bw``), not strategy.py's ``--no-daemon``.
    """
    if spin_time:
        parser.add_argument(
            '--spin-time', type=positive_float, default=DEFAULT_SPIN_TIME,
            help='Spin time in seconds to wait for discovery (default: %(default)s)')
    parser.add_argument(
        '-s', '--use-sim-time', action='store_true',
        help='Enable ROS simulation time')
    if daemon:
        parser.add_argument(
            '--no-daemon', action='store_true',
            help='Accepted for compatibility: this ros2 never uses a daemon')


def environment_error(exc) -> str:
    """One line for rcl's refusal to start, naming the environment variable's value."""
    reason = str(exc).split(', at ')[0].removeprefix('failed to initialize rcl: ')
    for name in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS'):
        if name in reason:
            return f'ros2: {name}={os.environ.get(name, "")!r} is not allowed: {reason}'
    return f'ros2: ROS could not start: {reason}'


class CliNode:
    """Context manager: init rclpy, create the hidden CLI node, clean up on exit."""

    def __init__(self, args, node_name=None):
        self._name = node_name or f'_ros2cli_{os.getpid()}'
        self._use_sim_time = getattr(args, 'use_sim_time', False)
        self._node = None

    def __enter__(self):
        try:
            rclpy.init(args=[])
        except rclpy_implementation.RCLError as exc:
            raise EnvironmentRefused(environment_error(exc)) from None
        self._node = rclpy.create_node(
            self._name,
            start_parameter_services=False,
            enable_rosout=False,
            parameter_overrides=[Parameter('use_sim_time', value=self._use_sim_time)],
            automatically_declare_parameters_from_overrides=True)
        return self._node

    def __exit__(self, *exc):
        self._node.destroy_node()
        rclpy.try_shutdown()
        return False


def spin_until(node, condition, timeout=None):
    """Spin ``node`` until ``condition()`` holds; False once ``timeout`` seconds have passed."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while not condition():
        remaining = _POLL if deadline is None else deadline - time.monotonic()
        if remaining <= 0.0:
            return False
        spin_once(node, min(_POLL, remaining))
    return True


def spin_for(node, seconds):
    """Spin ``node`` for ``seconds`` (lets discovery run)."""
    spin_until(node, lambda: False, seconds)


def spin_once(node, timeout_sec):
    """One executor step; a context shut down by a signal raises ExternalShutdownException."""
    rclpy.spin_once(node, timeout_sec=timeout_sec)
    if not node.context.ok():  # shut down after the step's wait: no exception from rclpy
        raise ExternalShutdownException


def absolute_node_name(name):
    """``controller`` -> ``/controller``; absolute names are kept."""
    return name if name.startswith('/') else '/' + name


def node_names(node, include_hidden=False):
    """Full names of the nodes in the graph, sorted (duplicates kept)."""
    names = []
    for name, namespace in node.get_node_names_and_namespaces():
        full = namespace.rstrip('/') + '/' + name
        if include_hidden or not topic_or_service_is_hidden(full):
            names.append(full)
    return sorted(names)


def wait_for_node(node, full_name, timeout, include_hidden=False):
    """Poll the graph until ``full_name`` is there; raise ``CliError('Node not found')``."""
    if not spin_until(node, lambda: full_name in node_names(node, include_hidden), timeout):
        raise CliError('Node not found')


def expand_topic(node, topic_name):
    """Resolve a relative topic name against the CLI node (root namespace); a valid full name."""
    try:
        topic = expand_topic_name(topic_name, node.get_name(), node.get_namespace())
    except ValueError as e:
        raise CliError(f"Invalid topic name '{topic_name}': {e}") from None
    try:
        validate_full_topic_name(topic)
    except InvalidTopicNameException as e:
        # rclpy's message is 'Invalid topic name: WHY:' over three lines (name, caret)
        reason = str(e).splitlines()[0].partition(': ')[2].rstrip(':')
        raise CliError(f"Invalid topic name '{topic_name}': {reason}") from None
    return topic


def topic_names_and_types(node, include_hidden=False):
    """``[(name, [types])]`` of the graph's topics, sorted by name."""
    return sorted(
        (name, types) for name, types in node.get_topic_names_and_types()
        if include_hidden or not topic_or_service_is_hidden(name))


def service_names_and_types(node, include_hidden=False):
    """``[(name, [types])]`` of the graph's services, sorted by name."""
    return sorted(
        (name, types) for name, types in node.get_service_names_and_types()
        if include_hidden or not topic_or_service_is_hidden(name))


def topic_types(node, topic_name):
    """The types published or subscribed on ``topic_name`` (empty if unknown)."""
    return dict(node.get_topic_names_and_types()).get(topic_name, [])


def discover_topic_type(node, topic_name, spin_time, wait_forever=False):
    """The one type of the topic ``topic_name`` names, as ros2topic's ``get_msg_class`` finds it.

    Not in the graph within ``spin_time`` seconds: ros2cli's warning on stdout, then None, or
    with ``wait_forever`` (``topic hz``) the type once the topic shows up.
    """
    topic = expand_topic(node, topic_name)
    if not spin_until(node, lambda: topic_types(node, topic), spin_time):
        print(f'WARNING: topic [{topic_name}] does not appear to be published yet')
        if not wait_forever:
            return None
        spin_until(node, lambda: topic_types(node, topic))
    types = topic_types(node, topic)
    if len(types) > 1:
        raise CliError(f"Cannot echo topic '{topic_name}', as it contains more than one type: "
                       f"[{', '.join(types)}]")
    return types[0]


def add_qos_arguments(parser, action, default_profile):
    """Add ros2cli's ``--qos-*`` options (``action`` is 'publish' or 'subscribe')."""
    parser.add_argument(
        '--qos-profile', choices=QoSPresetProfiles.short_keys(),
        help=f'Quality of service preset profile to {action} with '
             f'(default: {default_profile})')
    parser.add_argument(
        '--qos-depth', metavar='N', type=nonnegative_int,
        help=f'Queue size setting to {action} with '
             '(overrides depth value of --qos-profile option)')
    parser.add_argument(
        '--qos-history', choices=QoSHistoryPolicy.short_keys(),
        help=f'History of samples setting to {action} with '
             '(overrides history value of --qos-profile option)')
    parser.add_argument(
        '--qos-reliability', choices=QoSReliabilityPolicy.short_keys(),
        help=f'Quality of service reliability setting to {action} with '
             '(overrides reliability value of --qos-profile option)')
    parser.add_argument(
        '--qos-durability', choices=QoSDurabilityPolicy.short_keys(),
        help=f'Quality of service durability setting to {action} with '
             '(overrides durability value of --qos-profile option)')


def qos_given(args):
    """True if any ``--qos-*`` option was given."""
    return any(getattr(args, key) is not None for key in (
        'qos_profile', 'qos_depth', 'qos_history', 'qos_reliability', 'qos_durability'))


def qos_from_args(args, default_profile):
    """The QoS profile the ``--qos-*`` options describe, on top of a preset."""
    # A shallow copy: the presets are shared objects; their Durations are never mutated.
    profile = copy.copy(
        QoSPresetProfiles.get_from_short_key(args.qos_profile or default_profile))
    if args.qos_history is not None:
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_reliability is not None:
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_durability is not None:
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_depth is not None:
        profile.depth = args.qos_depth
    elif profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
        profile.depth = 1
    return profile
