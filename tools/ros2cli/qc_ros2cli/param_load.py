"""``ros2 param load|delete``: set a node's parameters from a parameter file, or delete one.

As ros2param/verb/load.py and delete.py (ros2cli 0.32): the node is waited for first ('Node not
found'); then one ``set_parameters`` call. ``load`` reads the file as rclpy's
``parameter_dict_from_yaml_file`` does for ros2cli -- the parameters of *every* node section of
the file, ``/**`` first unless ``--no-use-wildcard`` -- and prints ``Set parameter NAME
successful`` per parameter; ``delete`` sets the parameter to NOT_SET. A parameter the node
refuses is reported on stderr with exit status 0, as in ros2cli.
"""

import sys

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rclpy.parameter import parameter_dict_from_yaml_file
import yaml

from qc_ros2cli.cli import CliError
from qc_ros2cli.param_client import add_node_name, add_timeout, call, wait_for_target
from qc_ros2cli.ros import CliNode


def add_parsers(verbs):
    """Add the ``load`` and ``delete`` verbs (arguments in ros2param's order)."""
    load = verbs.add_parser(
        'load', help='Load parameter file for a node',
        description='Load parameter file for a node')
    add_node_name(load)
    load.add_argument('parameter_file', help='Parameter file')
    load.add_argument(
        '--no-use-wildcard', action='store_true',
        help="Do not load parameters in the '/**' namespace into the node")
    add_timeout(load)
    load.set_defaults(func=load_verb)

    delete = verbs.add_parser('delete', help='Delete parameter', description='Delete parameter')
    add_node_name(delete)
    delete.add_argument('parameter_name', help='Name of the parameter')
    add_timeout(delete)
    delete.set_defaults(func=delete_verb)


def load_verb(args):
    """Set the file's parameters on the node; one line per parameter."""
    with CliNode(args) as node:
        name = wait_for_target(node, args)
        parameters = read_parameter_file(args.parameter_file, not args.no_use_wildcard)
        response = call(node, name, 'set_parameters', parameters=parameters,
                        timeout=args.timeout)
    for parameter, result in zip(parameters, response.results):
        _report(result, f'Set parameter {parameter.name} successful',
                f'Set parameter {parameter.name} failed')
    return 0


def delete_verb(args):
    """Delete (undeclare) one parameter of the node."""
    parameter = Parameter(name=args.parameter_name,
                          value=ParameterValue(type=ParameterType.PARAMETER_NOT_SET))
    with CliNode(args) as node:
        name = wait_for_target(node, args)
        response = call(node, name, 'set_parameters', parameters=[parameter],
                        timeout=args.timeout)
    _report(response.results[0], 'Deleted parameter successfully', 'Deleting parameter failed')
    return 0


def read_parameter_file(path, use_wildcard):
    """The Parameter messages of a parameter file, in the order rclpy reads them.

    rclpy's own refusals ('Param file does not contain selected parameters', 'YAML file is not a
    valid ROS parameter file for node /x') are reported as they are; an unreadable file, bad
    YAML or a file that is no mapping of node names as one line (ros2cli: a traceback).
    """
    try:
        return list(parameter_dict_from_yaml_file(path, use_wildcard).values())
    except RuntimeError as e:
        raise CliError(str(e).strip()) from None
    except OSError as e:
        raise CliError(f"Failed to read parameter file '{path}': {e.strerror}") from None
    except yaml.YAMLError as e:
        raise CliError(f"Parameter file '{path}' is not valid YAML: "
                       f"{' '.join(str(e).split())}") from None
    except (AttributeError, AssertionError, TypeError, ValueError):
        raise CliError(f"YAML file '{path}' is not a valid ROS parameter file") from None


def _report(result, success, failure):
    """``success`` on stdout, or ``failure`` on stderr, with the node's reason if it gave one."""
    reason = f': {result.reason}' if result.reason else ''
    if result.successful:
        print(success + reason)
    else:
        print(failure + reason, file=sys.stderr)
