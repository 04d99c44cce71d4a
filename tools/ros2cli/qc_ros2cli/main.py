"""Entry point of the ``ros2`` command: parse ``ros2 <command> [<verb>] ...`` and dispatch.

Exit status as ros2cli's ``main`` (ros2cli/cli.py) gives it: 0 on success, 1 on a reported
failure (one line on stderr), 2 on a bad argument (argparse) and on SIGINT (``signal.SIGINT``,
Ctrl-C), 15 on SIGTERM (``signal.SIGTERM``: rclpy shuts the context down, no KeyboardInterrupt).
"""

import argparse
import os
import signal
import sys

from rclpy.executors import ExternalShutdownException

from qc_ros2cli import bag, node, param, run, topic
from qc_ros2cli.cli import CliError, EnvironmentRefused

#: Command modules; each has ``register(commands)`` adding its parser with a ``func`` default.
COMMANDS = (bag, node, param, run, topic)


def build_parser():
    """The ``ros2`` argument parser with every command and verb."""
    parser = argparse.ArgumentParser(
        prog='ros2', description='ros2 is an extensible command-line tool for ROS 2.',
        epilog='Call `ros2 <command> -h` for more detailed usage.')
    commands = parser.add_subparsers(title='Commands', dest='command', metavar='<command>')
    for command in COMMANDS:
        command.register(commands)
    parser.set_defaults(func=lambda args: parser.print_help() or 0)
    return parser


def main(argv=None):
    """Run the command line ``argv`` (default: ``sys.argv[1:]``); return the exit status."""
    sys.stdout.reconfigure(line_buffering=True)
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except EnvironmentRefused as e:
        print(e, file=sys.stderr)
        return 2
    except CliError as e:
        print(e, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return int(signal.SIGINT)
    except ExternalShutdownException:
        return int(signal.SIGTERM)
    except BrokenPipeError:
        # Reader went away (e.g. `ros2 topic echo ... | head`): stop quietly.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
