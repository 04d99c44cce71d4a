"""``ros2 bag record``: exec qc_bringup's ``record`` executable with the same arguments.

The recorder is ``ros2 run qc_bringup record`` (rosbag2-compatible bags, storage ``mcap``); this
verb finds it through the ament index like ``ros2 run`` and replaces itself with it, so signals
(Ctrl-C, SIGTERM) reach the recorder directly. ``play`` and ``info`` are not provided here.
"""

import argparse
import os

from qc_ros2cli.cli import CliError, add_verbs
from qc_ros2cli.run import executable_path

RECORD_PACKAGE = 'qc_bringup'
RECORD_EXECUTABLE = 'record'


def register(commands):
    """Add ``bag`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'bag', help='Various rosbag related sub-commands',
        description='Various rosbag related sub-commands')
    verbs = add_verbs(parser)
    # No option prefix of its own: every argument, '-a' and '-h' too, goes to the recorder.
    record = verbs.add_parser(
        'record', help='Record ROS data to a bag', add_help=False, prefix_chars='+',
        description='Record ROS data to a bag (storage mcap); options as the `record` '
                    'executable of qc_bringup (`ros2 bag record -h`).')
    record.add_argument('argv', nargs=argparse.REMAINDER,
                        help='topics and options, passed to the recorder')
    record.set_defaults(func=record_verb)


def record_verb(args):
    """Exec the recorder (does not return unless it cannot be started)."""
    path = executable_path(RECORD_PACKAGE, RECORD_EXECUTABLE)
    command = [path, *args.argv]
    try:
        os.execv(command[0], command)
    except OSError as e:
        raise CliError(f"Failed to execute '{command[0]}': {e.strerror}") from None
