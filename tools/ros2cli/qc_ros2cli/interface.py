"""``ros2 interface list|show``: the interface types installed and their definitions.

As ros2interface/verb/list.py and show.py (ros2cli 0.32): ``list`` prints ``Messages:``,
``Services:`` and ``Actions:``, each with its ``pkg/kind/Name`` lines indented by four spaces;
``show`` prints the definition file, each nested message type's definition under its field,
indented by one tab per level, without comments and blank lines.
"""

import argparse
import sys

from rosidl_adapter.parser import (
    ACTION_REQUEST_RESPONSE_SEPARATOR,
    SERVICE_REQUEST_RESPONSE_SEPARATOR,
    InvalidSpecification,
    parse_message_string,
)

from qc_ros2cli.cli import CliError, add_verbs
from qc_ros2cli.interfaces import interface_names, interface_path

_SECTIONS = (('only_msgs', 'Messages:', 'msg'), ('only_srvs', 'Services:', 'srv'),
             ('only_actions', 'Actions:', 'action'))
_SEPARATORS = (SERVICE_REQUEST_RESPONSE_SEPARATOR, ACTION_REQUEST_RESPONSE_SEPARATOR)


def register(commands):
    """Add ``interface`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'interface', help='Show information about ROS interfaces',
        description='Show information about ROS interfaces')
    verbs = add_verbs(parser)

    list_ = verbs.add_parser(
        'list', help='List all interface types available',
        description='List all interface types available')
    list_.add_argument(
        '-m', '--only-msgs', action='store_true', help='Print out only the message types')
    list_.add_argument(
        '-s', '--only-srvs', action='store_true', help='Print out only the service types')
    list_.add_argument(
        '-a', '--only-actions', action='store_true', help='Print out only the action types')
    list_.set_defaults(func=list_verb)

    show = verbs.add_parser(
        'show', help='Output the interface definition',
        description='Output the interface definition')
    comments = show.add_mutually_exclusive_group()
    comments.add_argument(
        '--all-comments', action='store_true',
        help='Show all comments, including for nested interface definitions')
    comments.add_argument(
        '--no-comments', action='store_true', help='Show no comments or whitespace')
    show.add_argument(
        'type', action=_TypeOrStdin,
        help="Show an interface definition (e.g. 'example_interfaces/msg/String'). "
             "Passing '-' reads the argument from stdin (e.g. "
             "'ros2 topic type /chatter | ros2 interface show -').")
    show.set_defaults(func=show_verb)


class _TypeOrStdin(argparse.Action):
    """The type argument; ``-`` takes it from the first line of a pipe on stdin."""

    def __call__(self, parser, namespace, values, option_string=None):
        if values == '-':
            if sys.stdin.isatty():
                parser.error('expected stdin pipe')
            values = sys.stdin.readline().strip()
        if not values:
            parser.error('the passed value is empty')
        setattr(namespace, self.dest, values)


def list_verb(args):
    """Print the selected sections (all three when none is selected), names sorted."""
    selected = [s for s in _SECTIONS if getattr(args, s[0])] or _SECTIONS
    for _, title, kind in selected:
        print(title)
        for package, names in sorted(interface_names(kind).items()):
            for name in names:
                print(f'    {package}/{name}')
    return 0


def show_verb(args):
    """Print the definition of ``args.type`` (``pkg/msg/Name``, ``pkg/srv/Name``...)."""
    try:
        _show(args.type, comments=not args.no_comments, nested_comments=args.all_comments)
    except BrokenPipeError:
        raise  # main's: the reader went away
    except (ValueError, LookupError, OSError, InvalidSpecification) as e:
        raise CliError(str(e)) from None
    return 0


def _show(name, comments, nested_comments, depth=0):
    """Print one definition at ``depth`` tabs; recurse into each field of a message type."""
    for text, spec in _lines(name):
        shown = text if comments else _without_comments(text, spec)
        if shown is None:
            continue
        print('\t' * depth + shown if shown else '')
        nested = _nested_type(spec)
        if nested:
            _show(nested, nested_comments, nested_comments, depth + 1)


def _lines(name):
    """``(text, spec)`` per line of the definition file; spec None for a ``---`` separator."""
    parts = name.split('/')
    if len(parts) != 3:
        raise ValueError(f"Invalid name '{name}'. Expected three parts separated by '/'")
    package, _, type_name = parts
    with open(interface_path(name)) as definition:
        lines = [line.rstrip() for line in definition]
    for text in lines:
        spec = None if text in _SEPARATORS else parse_message_string(package, type_name, text)
        yield text, spec


def _without_comments(text, spec):
    """The line without its comment; None for a blank or comment-only line.

    A bare ``#`` is no comment to rosidl_adapter's parser (no text): kept, as ros2cli keeps it.
    """
    if not text or (spec is not None and spec.annotations['comment']):
        return None
    member = _member(spec)
    comment = member.annotations['comment'] if member is not None else None
    if comment:
        return text[:text.find(comment[0]) - 1].strip()
    return text


def _member(spec):
    """The field (else the constant) a definition line declares, if any."""
    if spec is None:
        return None
    if spec.fields:
        return spec.fields[0]
    return spec.constants[0] if spec.constants else None


def _nested_type(spec):
    """``pkg/msg/Name`` of the line's field if it is of a message type (arrays too), else None."""
    if spec is None or not spec.fields or '/' not in str(spec.fields[0].type):
        return None
    field_type = spec.fields[0].type
    type_name = str(field_type)
    if field_type.is_array:
        type_name = type_name[:type_name.find('[')]
    return type_name.replace('/', '/msg/')
