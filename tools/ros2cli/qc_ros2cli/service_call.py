"""``ros2 service call``: call a service with a request given as YAML, once or at ``--rate``.

As ros2service/verb/call.py (ros2cli 0.32): the request is built like ``topic pub``'s message
(``header: auto`` / ``now`` not expanded), ``waiting for service to become available...`` is
printed if the service is not there at once, and the call waits for it for ever. Each call
prints ``requester: making request: <repr>`` and ``response:`` then ``<repr>``, each followed
by a blank line.
"""

import importlib
import sys
import time

import yaml

from qc_ros2cli.cli import CliError
from qc_ros2cli.ros import CliNode, spin_for, spin_until
from qc_ros2cli.yaml_msg import set_message_fields

# ros2cli/node/__init__.py's NODE_NAME_PREFIX
_NODE_NAME_PREFIX = '_ros2cli'


def add_parser(verbs):
    """Add the ``call`` verb."""
    parser = verbs.add_parser('call', help='Call a service', description='Call a service')
    parser.add_argument(
        'service_name', help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    parser.add_argument(
        'service_type', help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    values = parser.add_mutually_exclusive_group()
    values.add_argument(
        'values', nargs='?', default='{}',
        help="Values to fill the service request with in YAML format (e.g. '{a: 1, b: 2}'), "
             'otherwise the service request will be published with default values')
    values.add_argument(
        '--stdin', action='store_true', help='Read values from standard input')
    parser.add_argument(
        '-r', '--rate', metavar='N', type=float, help='Repeat the call at a specific rate in Hz')
    parser.set_defaults(func=main)


def main(args):
    """Build the request, wait for the service, call it (every ``1 / rate`` s with ``-r``)."""
    if args.rate is not None and args.rate <= 0:
        raise CliError('rate must be greater than zero')
    package, srv_name, srv_type = _service_type(args.service_type)
    text = sys.stdin.buffer.read() if args.stdin else args.values
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise CliError(f"The passed value is not valid YAML: {' '.join(str(e).split())}") from None
    request = srv_type.Request()
    try:
        set_message_fields(request, values)
    except (AttributeError, AssertionError, TypeError, ValueError) as e:
        raise CliError(f'Failed to populate field: {e}') from None

    with CliNode(args, node_name=f'{_NODE_NAME_PREFIX}_requester_{package}_{srv_name}') as node:
        client = node.create_client(srv_type, args.service_name)
        if not client.service_is_ready():
            print('waiting for service to become available...')
            spin_until(node, client.service_is_ready)
        while True:
            print(f'requester: making request: {request!r}\n')
            last_call = time.monotonic()
            future = client.call_async(request)
            spin_until(node, future.done)
            if future.result() is None:
                raise CliError(f'Exception while calling service: {future.exception()!r}')
            print(f'response:\n{future.result()!r}\n')
            if args.rate is None:
                break
            spin_for(node, last_call + 1.0 / args.rate - time.monotonic())
    return 0


def _service_type(type_name):
    """``(package, name, class)`` of ``pkg/srv/Name`` (or ``pkg/Name``), as ros2cli checks it."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'srv', parts[1]]
    try:
        srv_type = getattr(importlib.import_module('.'.join(parts[:-1])), parts[-1])
    except (AttributeError, ImportError, TypeError, ValueError):  # TypeError: '/Name'
        raise CliError('The passed service type is invalid') from None
    if not (hasattr(srv_type, 'Request') and hasattr(srv_type, 'Response')):
        raise CliError('The passed type is not a service')
    return parts[0], parts[-1], srv_type
