"""``--help`` for the node executables: their usage and every parameter they declare (name,
default, range or choices, what it is, with its unit) printed at once, without starting ROS
(ROS-free: the node's own declaring function runs on a ``ParameterListing``, so the list is
the one the node declares)."""

import math
import sys

__all__ = ['HELP_FLAGS', 'ParameterListing', 'help_requested', 'print_usage']

HELP_FLAGS = ('-h', '--help')


def help_requested(args=None) -> bool:
    """Whether the program's own arguments (before ``--ros-args``) ask for help."""
    args = sys.argv[1:] if args is None else list(args)[1:]
    own = args[:args.index('--ros-args')] if '--ros-args' in args else args
    return any(arg in HELP_FLAGS for arg in own)


class _Declared:
    def __init__(self, value):
        self.value = value


class ParameterListing:
    """Stands in for a node to a function that declares parameters: records each one."""

    def __init__(self):
        self.parameters = []  # (name, default, descriptor)

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        from rcl_interfaces.msg import ParameterDescriptor

        self.parameters.append((name, value, descriptor or ParameterDescriptor()))
        return _Declared(value)


def _shown(value) -> str:
    kind = getattr(value, 'name', None)
    if kind is not None and type(value).__name__ == 'Type':  # rclpy's Parameter.Type: no default
        return f'unset ({kind.lower()})'
    if isinstance(value, float):
        return f'{value:g}' if math.isfinite(value) else str(value)
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_shown(v) for v in value) + ']'
    return str(value).lower() if isinstance(value, bool) else str(value)


def _range(descriptor) -> str:
    for ranges in (descriptor.floating_point_range, descriptor.integer_range):
        if ranges:
            return f' [{_shown(ranges[0].from_value)}, {_shown(ranges[0].to_value)}]'
    return ''


def print_usage(package: str, executable: str, docstring: str, declare) -> int:
    """Print the usage of ``ros2 run package executable``, the first paragraph of its
    ``docstring`` (less a leading ``ros2 run ...``:) and each parameter ``declare(listing)``
    declares, one line each; return 0 (the exit status)."""
    listing = ParameterListing()
    declare(listing)
    width = max((len(name) for name, _, _ in listing.parameters), default=0)
    summary = ' '.join(docstring.strip().split('\n\n')[0].split())
    if summary.startswith('``ros2 run') and '``: ' in summary:
        summary = summary.split('``: ', 1)[1]
    lines = [f'usage: ros2 run {package} {executable} [--ros-args -p NAME:=VALUE ... '
             '--params-file FILE]', '', summary, '',
             'parameters (name, default [range], what it is; read_only ones are set at start '
             'only):']
    for name, value, descriptor in listing.parameters:
        fixed = ' (read_only)' if descriptor.read_only else ''
        lines.append(f'  {name.ljust(width)}  {_shown(value)}{_range(descriptor)}: '
                     f'{descriptor.description}{fixed}')
    print('\n'.join(lines))
    return 0
