"""``ros2 bag record|play|info``.

``record`` and ``play`` exec qc_bringup's ``record`` and ``replay`` executables with the same
arguments (rosbag2-compatible bags, storage ``mcap``), found through the ament index like
``ros2 run``, so signals (Ctrl-C, SIGTERM) reach them directly. ``info`` prints the summary
rosbag2 prints, from ``qc_bringup.bag_reader``.
"""

import argparse
import os

from qc_ros2cli.cli import CliError, add_verbs
from qc_ros2cli.run import executable_path

RECORD_PACKAGE = 'qc_bringup'
RECORD_EXECUTABLE = 'record'
PLAY_EXECUTABLE = 'replay'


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
    play = verbs.add_parser(
        'play', help='Play back ROS data from a bag', add_help=False, prefix_chars='+',
        description='Play back ROS data from a bag (storage mcap); options as the `replay` '
                    'executable of qc_bringup (`ros2 bag play -h`).')
    play.add_argument('argv', nargs=argparse.REMAINDER,
                      help='bag path and options, passed to the player')
    play.set_defaults(func=play_verb)
    info = verbs.add_parser(
        'info', help='Print information about a bag to the screen',
        description='Print information about a bag to the screen')
    info.add_argument('bag_path', help='Bag to open')
    info.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                      help="Storage implementation of bag (only 'mcap').")
    info.add_argument('-t', '--topic-name', action='store_true',
                      help='Only display topic names.')
    info.set_defaults(func=info_verb)


def record_verb(args):
    """Exec the recorder (does not return unless it cannot be started)."""
    _exec(RECORD_EXECUTABLE, args.argv)


def play_verb(args):
    """Exec the player (does not return unless it cannot be started)."""
    _exec(PLAY_EXECUTABLE, args.argv)


def info_verb(args):
    """Print the bag's summary as ``ros2 bag info`` does."""
    try:
        from qc_bringup.bag_reader import open_bag, summary
    except ImportError as e:
        raise CliError(f'cannot read bags: {e} (source install/setup.bash first)') from None
    try:
        bag = open_bag(args.bag_path)
    except ValueError as e:
        raise CliError(str(e)) from None
    if args.topic_name:
        for name in bag.topics:
            print(name)
    else:
        print(summary(bag))
    return 0


def _exec(executable, argv):
    path = executable_path(RECORD_PACKAGE, executable)
    command = [path, *argv]
    try:
        os.execv(command[0], command)
    except OSError as e:
        raise CliError(f"Failed to execute '{command[0]}': {e.strerror}") from None
