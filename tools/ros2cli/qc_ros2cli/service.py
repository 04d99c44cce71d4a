"""``ros2 service call|list|type``: parsers, ``list`` and ``type``; ``call`` is service_call.py.

As ros2service/verb/*.py (ros2cli 0.32). Hidden services (a name part starting with ``_``) are
left out unless ``--include-hidden-services`` is given: for ``list`` after the verb, for ``type``
before it (``ros2 service --include-hidden-services type NAME``), as ros2cli has it.
"""

from qc_ros2cli import service_call
from qc_ros2cli.cli import add_verbs
from qc_ros2cli.ros import (
    DEFAULT_SPIN_TIME,
    CliNode,
    add_node_arguments,
    service_names_and_types,
    spin_for,
    spin_until,
)


def register(commands):
    """Add ``service`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'service', help='Various service related sub-commands',
        description='Various service related sub-commands')
    parser.add_argument(
        '--include-hidden-services', action='store_true',
        help='Consider hidden services as well')
    verbs = add_verbs(parser)

    service_call.add_parser(verbs)

    list_ = verbs.add_parser(
        'list', help='Output a list of available services',
        description='Output a list of available services')
    add_node_arguments(list_)
    list_.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the service type')
    list_.add_argument(
        '-c', '--count-services', action='store_true',
        help='Only display the number of services discovered')
    list_.add_argument(
        '--include-hidden-services', action='store_true',
        help='Consider hidden services as well')
    list_.set_defaults(func=list_verb)

    # ros2service/verb/type.py takes no node options: its discovery time is fixed
    type_ = verbs.add_parser(
        'type', help="Output a service's type", description="Output a service's type")
    type_.add_argument(
        'service_name',
        help="Name of the ROS service to get type (e.g. '/talker/list_parameters')")
    type_.set_defaults(func=type_verb)


def list_verb(args):
    """Print the service names (``-t``: with their types; ``-c``: only their number)."""
    with CliNode(args) as node:
        spin_for(node, args.spin_time)
        services = service_names_and_types(node, args.include_hidden_services)
    if args.count_services:
        print(len(services))
        return 0
    for name, types in services:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def type_verb(args):
    """Print each type of the service named exactly ``service_name``; status 1, silent, if not.

    The service is looked for until DEFAULT_SPIN_TIME has passed.
    """
    def types():
        return dict(service_names_and_types(node, args.include_hidden_services)).get(
            args.service_name)

    with CliNode(args) as node:
        spin_until(node, types, DEFAULT_SPIN_TIME)
        found = types()
    if found is None:
        return 1
    for service_type in found:
        print(service_type)
    return 0
