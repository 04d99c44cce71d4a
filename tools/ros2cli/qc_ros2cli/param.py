"""``ros2 param describe|get|set|list|dump|load|delete``: a node's parameters through its
parameter services (``load`` and ``delete`` are param_load.py)."""

import argparse
import re
import sys

from rcl_interfaces.msg import Parameter, ParameterType
import yaml

from qc_ros2cli import param_load
from qc_ros2cli.cli import CliError, add_verbs
from qc_ros2cli.param_client import (
    TYPES,
    add_hidden_nodes_option,
    add_node_name,
    add_timeout,
    call,
    parameter_type_name,
    parameter_value_to_python,
    parse_parameter_value,
    wait_for_target,
)
from qc_ros2cli.ros import CliNode, node_names, spin_for


def register(commands):
    """Add ``param`` and its verbs to the ``ros2`` sub-command parsers.

    Arguments are added in ros2param's order (ros2param/verb/*.py), so usage lines read alike.
    """
    parser = commands.add_parser(
        'param', help='Various param related sub-commands',
        description='Various param related sub-commands')
    verbs = add_verbs(parser)

    describe = verbs.add_parser(
        'describe', help='Show descriptive information about declared parameters',
        description='Show descriptive information about declared parameters')
    add_node_name(describe)
    describe.add_argument('parameter_names', nargs='+', help='Names of the parameters')
    add_timeout(describe)
    describe.set_defaults(func=describe_verb)

    get = verbs.add_parser('get', help='Get parameter', description='Get parameter')
    add_node_name(get)
    get.add_argument('parameter_name', help='Name of the parameter')
    get.add_argument('--hide-type', action='store_true', help='Hide the type information')
    add_timeout(get)
    get.set_defaults(func=get_verb)

    set_ = verbs.add_parser('set', help='Set parameter', description='Set parameter')
    add_node_name(set_)
    set_.add_argument('parameter_name', help='Name of the parameter')
    set_.add_argument('value', help='Value of the parameter (parsed as YAML)')
    add_timeout(set_)
    set_.set_defaults(func=set_verb)

    list_ = verbs.add_parser(
        'list', help='Output a list of available parameters',
        description='Output a list of available parameters')
    add_node_name(list_, optional=True, hidden_nodes=False)
    list_.add_argument(
        '--filter', nargs=1, type=_regex,
        help='Only parameters matching the regex expression will be showed. '
             'Supports `re` regex syntax.')
    add_hidden_nodes_option(list_)
    list_.add_argument(
        '--param-prefixes', nargs='+', default=[],
        help='Only list parameters with the provided prefixes')
    list_.add_argument(
        '--param-type', action='store_true', help='Print parameter types with parameter names')
    add_timeout(list_)
    list_.set_defaults(func=list_verb)

    dump = verbs.add_parser(
        'dump', help='Show all of the parameters of a node in a YAML file format',
        description='Show all of the parameters of a node in a YAML file format')
    add_node_name(dump)
    add_timeout(dump)
    dump.set_defaults(func=dump_verb)

    param_load.add_parsers(verbs)


def _regex(text):
    """Argparse type of ``--filter``: a compiled regular expression."""
    try:
        return re.compile(text)
    except re.error as e:
        raise argparse.ArgumentTypeError(f'invalid regular expression {text!r}: {e}') from None


def describe_verb(args):
    """Print each parameter's descriptor as ros2param/verb/describe.py lays it out."""
    with CliNode(args) as node:
        name = wait_for_target(node, args)
        response = call(node, name, 'describe_parameters', names=args.parameter_names,
                        timeout=args.timeout)
    for descriptor in response.descriptors:
        print('Parameter name:', descriptor.name)
        print('  Type:', parameter_type_name(descriptor.type))
        if descriptor.description:
            print('  Description:', descriptor.description)
        print('  Constraints:')
        if descriptor.read_only:
            print('    Read only: true')
        ranges = [*descriptor.floating_point_range, *descriptor.integer_range]
        if ranges:
            print('    Min value:', ranges[0].from_value)
            print('    Max value:', ranges[0].to_value)
            if ranges[0].step:
                print('    Step:', ranges[0].step)
        if descriptor.additional_constraints:
            print('    Additional constraints:', descriptor.additional_constraints)
    return 0


def get_verb(args):
    """Print one parameter's value with its type label, as ros2param/verb/get.py does."""
    with CliNode(args) as node:
        name = wait_for_target(node, args)
        response = call(node, name, 'get_parameters', names=[args.parameter_name],
                        timeout=args.timeout)
    if not response.values:
        raise CliError('Parameter not set')
    pvalue = response.values[0]
    if pvalue.type == ParameterType.PARAMETER_NOT_SET:
        label, value = 'Parameter not set.', None
    elif pvalue.type in TYPES:
        label, value = TYPES[pvalue.type][0], parameter_value_to_python(pvalue)
    else:
        raise CliError(f"Unknown parameter type '{pvalue.type}'")
    if args.hide_type:
        print(value)
    else:
        print(label) if value is None else print(label, value)
    return 0


def set_verb(args):
    """Set one parameter; the value is guessed from YAML (``[1.0, 2.0]``, ``.nan``, ``true``).

    A set the node refuses is reported on stderr with exit status 0, as ros2param/verb/set.py
    does.
    """
    parameter = Parameter(name=args.parameter_name, value=parse_parameter_value(args.value))
    with CliNode(args) as node:
        name = wait_for_target(node, args)
        response = call(node, name, 'set_parameters', parameters=[parameter],
                        timeout=args.timeout)
    result = response.results[0]
    if result.successful:
        print('Set parameter successful' + (f': {result.reason}' if result.reason else ''))
    else:
        print('Setting parameter failed' + (f': {result.reason}' if result.reason else ''),
              file=sys.stderr)
    return 0


def list_verb(args):
    """List the parameter names of one node, or of every node (under ``/node:`` headers).

    ``--filter`` keeps the names the regex matches at their start (``re.match``); a node left
    with no names gets no header, as in ros2param/verb/list.py.
    """
    pattern = args.filter[0] if args.filter else None
    with CliNode(args) as node:
        if args.node_name:
            targets = [wait_for_target(node, args)]
        else:
            spin_for(node, args.spin_time)
            services = dict(node.get_service_names_and_types())
            targets = [n for n in node_names(node, args.include_hidden_nodes)
                       if f'{n}/list_parameters' in services]
        for target in targets:
            response = call(node, target, 'list_parameters', prefixes=args.param_prefixes,
                            timeout=args.timeout)
            names = [name for name in sorted(response.result.names)
                     if pattern is None or pattern.match(name)]
            if not args.node_name and names:
                print(f'{target}:')
            if args.param_type:
                described = call(node, target, 'describe_parameters', names=names,
                                 timeout=args.timeout)
                types = {d.name: parameter_type_name(d.type) for d in described.descriptors}
                for name in names:
                    print(f'  {name} (type: {types[name]})')
            else:
                for name in names:
                    print(f'  {name}')
    return 0


def dump_verb(args):
    """Print all parameters of a node as a parameter YAML file (``/node: ros__parameters:``)."""
    with CliNode(args) as node:
        name = wait_for_target(node, args)
        names = sorted(call(node, name, 'list_parameters', timeout=args.timeout).result.names)
        values = call(node, name, 'get_parameters', names=names, timeout=args.timeout).values
    parameters = {}
    for pname, pvalue in zip(names, values):
        _insert(parameters, pname, parameter_value_to_python(pvalue))
    print(yaml.safe_dump({name: {'ros__parameters': parameters}}, default_flow_style=False))
    return 0


def _insert(tree, dotted_name, value):
    """Nest ``a.b.c`` under ``a: b: c:`` as ros2 param dump does."""
    head, sep, rest = dotted_name.partition('.')
    if sep:
        _insert(tree.setdefault(head, {}), rest, value)
    else:
        tree[dotted_name] = value
