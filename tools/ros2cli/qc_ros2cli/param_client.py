"""What the ``ros2 param`` verbs share: their node options, waiting for the target node, calls
to its parameter services and ParameterValue conversions (as ros2param/api, ros2cli 0.32)."""

from rcl_interfaces.msg import ParameterType, ParameterValue
import rcl_interfaces.srv
from rclpy.parameter import get_parameter_value
import yaml

from qc_ros2cli.cli import CliError, nonnegative_float
from qc_ros2cli.ros import (
    DEFAULT_TIMEOUT,
    absolute_node_name,
    add_node_arguments,
    spin_until,
    wait_for_node,
)

# ParameterType -> (`param get` label, its type name, ParameterValue field); the labels are
# ros2param/verb/get.py's, the names ros2param/api's get_parameter_type_string.
TYPES = {
    ParameterType.PARAMETER_BOOL: ('Boolean value is:', 'boolean', 'bool_value'),
    ParameterType.PARAMETER_INTEGER: ('Integer value is:', 'integer', 'integer_value'),
    ParameterType.PARAMETER_DOUBLE: ('Double value is:', 'double', 'double_value'),
    ParameterType.PARAMETER_STRING: ('String value is:', 'string', 'string_value'),
    ParameterType.PARAMETER_BYTE_ARRAY: ('Byte values are:', 'byte array', 'byte_array_value'),
    ParameterType.PARAMETER_BOOL_ARRAY: (
        'Boolean values are:', 'boolean array', 'bool_array_value'),
    ParameterType.PARAMETER_INTEGER_ARRAY: (
        'Integer values are:', 'integer array', 'integer_array_value'),
    ParameterType.PARAMETER_DOUBLE_ARRAY: (
        'Double values are:', 'double array', 'double_array_value'),
    ParameterType.PARAMETER_STRING_ARRAY: (
        'String values are:', 'string array', 'string_array_value'),
}
_SCALARS = (ParameterType.PARAMETER_BOOL, ParameterType.PARAMETER_INTEGER,
            ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING)

_SERVICES = {
    'get_parameters': 'GetParameters',
    'set_parameters': 'SetParameters',
    'list_parameters': 'ListParameters',
    'describe_parameters': 'DescribeParameters',
}


def add_node_name(parser, optional=False, hidden_nodes=True):
    """The node options, ``node_name`` and ``--include-hidden-nodes``, in ros2param's order."""
    add_node_arguments(parser)
    parser.add_argument(
        'node_name', nargs='?' if optional else None, help='Name of the ROS node')
    if hidden_nodes:
        add_hidden_nodes_option(parser)


def add_hidden_nodes_option(parser):
    """``--include-hidden-nodes``."""
    parser.add_argument(
        '--include-hidden-nodes', action='store_true', help='Consider hidden nodes as well')


def add_timeout(parser):
    """``--timeout N``: how long to wait for the node and its parameter services."""
    parser.add_argument(
        '--timeout', metavar='N', type=nonnegative_float, default=DEFAULT_TIMEOUT,
        help='Wait for N seconds until the node and its parameter services are available '
             '(default: %(default)s)')


def wait_for_target(node, args):
    """The target node's full name, once it is in the graph (else 'Node not found')."""
    name = absolute_node_name(args.node_name)
    wait_for_node(node, name, args.timeout, args.include_hidden_nodes)
    return name


def call(node, node_name, service, timeout, **fields):
    """Call ``<node_name>/<service>`` with a request built from ``fields``; its response."""
    srv_type = getattr(rcl_interfaces.srv, _SERVICES[service])
    client = node.create_client(srv_type, f'{node_name}/{service}')
    try:
        if not spin_until(node, client.service_is_ready, timeout):
            raise CliError(
                f'Wait for service timed out waiting for parameter services for node '
                f'{node_name}')
        future = client.call_async(srv_type.Request(**fields))
        if not spin_until(node, future.done, timeout):
            raise CliError(f"Timed out calling service '{node_name}/{service}'")
        if future.result() is None:
            raise CliError(
                f'Exception while calling service of node {node_name}: {future.exception()}')
        return future.result()
    finally:
        node.destroy_client(client)


def parse_parameter_value(text):
    """A ParameterValue guessed from YAML text, like ``ros2 param set`` (strings otherwise)."""
    try:
        return get_parameter_value(string_value=text)
    except yaml.YAMLError:
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=text)


def parameter_value_to_python(pvalue):
    """The plain Python value (arrays as lists) of a ParameterValue; None if not set."""
    if pvalue.type not in TYPES:
        return None
    value = getattr(pvalue, TYPES[pvalue.type][2])
    return value if pvalue.type in _SCALARS else list(value)


def parameter_type_name(parameter_type):
    """``double array``, ``not set``...: ros2param's ``get_parameter_type_string``."""
    return TYPES[parameter_type][1] if parameter_type in TYPES else 'not set'
