"""``ros2 run PKG EXE [args...]``: exec a package's executable found through the ament index.

A package's prefix is the first entry of ``AMENT_PREFIX_PATH`` holding the marker
``share/ament_index/resource_index/packages/PKG``; its executables live under ``lib/PKG``.
Unlike ros2cli (which runs a child process), the command *replaces itself* with the executable
(``os.execv``), so the PID is the node's and signals reach the node directly.
"""

import argparse
import os
import shlex
import shutil

from qc_ros2cli.cli import CliError


def register(commands):
    """Add ``run`` to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'run', help='Run a package specific executable',
        description='Run a package specific executable')
    parser.add_argument(
        '--prefix',
        help='Prefix command, which should go before the executable. Command must be wrapped '
             "in quotes if it contains spaces (e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument(
        'argv', nargs=argparse.REMAINDER, help='Pass arbitrary arguments to the executable')
    parser.set_defaults(func=main)


def main(args):
    """Find the executable and exec it with the remaining arguments (does not return)."""
    path = executable_path(args.package_name, args.executable_name)
    command = [path] + args.argv
    if args.prefix is not None:
        prefix = shlex.split(args.prefix)
        if not prefix:
            raise CliError('The --prefix command is empty')
        program = shutil.which(prefix[0])
        if program is None:
            raise CliError(f"Prefix command '{prefix[0]}' not found")
        command = [program] + prefix[1:] + command
    try:
        os.execv(command[0], command)
    except OSError as e:
        raise CliError(f"Failed to execute '{command[0]}': {e.strerror}") from None


def package_prefix(package_name):
    """The install prefix of ``package_name`` on AMENT_PREFIX_PATH, or None."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        marker = os.path.join(
            prefix, 'share', 'ament_index', 'resource_index', 'packages', package_name)
        if prefix and os.path.isfile(marker):
            return prefix
    return None


def executable_path(package_name, executable_name):
    """The one executable file named ``executable_name`` under ``<prefix>/lib/<package>``."""
    prefix = package_prefix(package_name)
    if prefix is None:
        raise CliError(f"Package '{package_name}' not found")
    matches = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, 'lib', package_name)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        path = os.path.join(dirpath, executable_name)
        if executable_name in filenames and os.access(path, os.X_OK):
            matches.append(path)
    if not matches:
        raise CliError('No executable found')
    if len(matches) > 1:
        raise CliError('Multiple executables found:' + ''.join(f'\n- {p}' for p in matches))
    return matches[0]
