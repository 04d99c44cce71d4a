"""``ros2 node list``: the nodes in the graph."""

import sys

from qc_ros2cli.cli import add_verbs
from qc_ros2cli.ros import CliNode, add_node_arguments, node_names, spin_for


def register(commands):
    """Add ``node`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'node', help='Various node related sub-commands',
        description='Various node related sub-commands')
    verbs = add_verbs(parser)
    list_ = verbs.add_parser(
        'list', help='Output a list of available nodes',
        description='Output a list of available nodes')
    list_.add_argument(
        '-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    list_.add_argument(
        '-c', '--count-nodes', action='store_true',
        help='Only display the number of nodes discovered')
    add_node_arguments(list_)
    list_.set_defaults(func=list_verb)


def list_verb(args):
    """Print the sorted full names of the nodes (or their number with ``-c``)."""
    with CliNode(args) as node:
        spin_for(node, args.spin_time)
        names = node_names(node, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
        return 0
    if len(set(names)) != len(names):
        print('WARNING: Be aware that there are nodes in the graph that share an exact name, '
              'which can have unintended side effects.', file=sys.stderr)
    for name in names:
        print(name)
    return 0
