"""Argument-parsing helpers shared by every command.

Errors never show a traceback. Argument errors are argparse's own, as in ros2cli: the usage line,
then ``ros2 topic hz: error: ...`` on stderr, exit status 2. Run-time errors are raised as
:class:`CliError`: one line on stderr, exit status 1.
"""

import argparse


class CliError(Exception):
    """A failure to report to the user as one line (exit status 1)."""


class EnvironmentRefused(CliError):
    """The environment names something ROS cannot start with, e.g. a ``ROS_DOMAIN_ID`` that is
    not a number: one line, exit status 2 (bad input), where ros2cli itself gives a traceback."""


def add_verbs(parser, title='Commands'):
    """Add the sub-command level to ``parser`` (a command group such as ``ros2 topic``)."""
    verbs = parser.add_subparsers(title=title, dest='verb', metavar='<command>')
    parser.set_defaults(func=lambda args: _print_help(parser))
    parser.epilog = f'Call `{parser.prog} <command> -h` for more detailed usage.'
    return verbs


def _print_help(parser):
    """Show a command group's help when it is called without a verb (like ros2cli)."""
    parser.print_help()
    return 0


def positive_int(text):
    """Argparse type: an integer > 0."""
    return _checked(int, text, lambda v: v > 0, 'value must be a positive integer')


def nonnegative_int(text):
    """Argparse type: an integer >= 0."""
    return _checked(int, text, lambda v: v >= 0, 'value must be a non-negative integer')


def positive_float(text):
    """Argparse type: a float > 0."""
    return _checked(float, text, lambda v: v > 0.0, 'value must be a positive number')


def nonnegative_float(text):
    """Argparse type: a float >= 0."""
    return _checked(float, text, lambda v: v >= 0.0, 'value must be a non-negative number')


def _checked(kind, text, ok, message):
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{message}, got {text!r}') from None
    if not ok(value):
        raise argparse.ArgumentTypeError(f'{message}, got {text!r}')
    return value
