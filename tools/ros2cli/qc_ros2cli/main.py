"""Entry point of the ``ros2`` command: parse ``ros2 <command> [<verb>] ...`` and dispatch.

Exit status as ros2cli's ``main`` (ros2cli/cli.py) gives it: 0 on success, 1 on a reported
failure (one line on stderr), 2 on a bad argument (argparse) and on SIGINT (``signal.SIGINT``,
Ctrl-C), 15 on SIGTERM (``signal.SIGTERM``: rclpy shuts the context down, no KeyboardInterrupt).
"""

import argparse
import importlib
import os
import signal
import sys

from qc_ros2cli.cli import CliError, EnvironmentRefused

#: Command modules (``qc_ros2cli.<name>``); each has ``register(commands)`` adding its parser
#: with a ``func`` default. Only the module of the command given is imported, as ros2cli loads
#: only the extension selected: ``pkg``, ``interface`` and ``run`` start without rclpy.
COMMANDS = ('bag', 'interface', 'node', 'param', 'pkg', 'run', 'service', 'topic')


def build_parser(argv=None):
    """The ``ros2`` argument parser: every command, or only the one ``argv`` starts with."""
    parser = argparse.ArgumentParser(
        prog='ros2', description='ros2 is an extensible command-line tool for ROS 2.',
        epilog='Call `ros2 <command> -h` for more detailed usage.')
    commands = parser.add_subparsers(title='Commands', dest='command', metavar='<command>')
    argv = sys.argv[1:] if argv is None else argv
    selected = [argv[0]] if argv and argv[0] in COMMANDS else COMMANDS
    for name in selected:
        importlib.import_module(f'qc_ros2cli.{name}').register(commands)
    parser.set_defaults(func=lambda args: parser.print_help() or 0)
    return parser


def main(argv=None):
    """Run the command line ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    sys.stdout.reconfigure(line_buffering=True)
    try:
        args = build_parser(argv).parse_args(argv)  # inside: Ctrl-C may come while it is built
        return args.func(args)
    except EnvironmentRefused as e:
        print(e, file=sys.stderr)
        return 2
    except CliError as e:
        print(e, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return int(signal.SIGINT)
    except BrokenPipeError:
        # Reader went away (e.g. `ros2 topic echo ... | head`): stop quietly.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as e:
        if _is_external_shutdown(e):
            return int(signal.SIGTERM)
        raise


def _is_external_shutdown(exc):
    """True for rclpy's ExternalShutdownException (only raised once rclpy is imported)."""
    executors = sys.modules.get('rclpy.executors')
    return executors is not None and isinstance(exc, executors.ExternalShutdownException)
