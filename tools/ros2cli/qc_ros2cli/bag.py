"""``ros2 bag record|play|reindex|info``.

``record``, ``play`` and ``reindex`` exec qc_bag's ``record``, ``replay`` and ``reindex``
executables with the same arguments (rosbag2-compatible bags, storage ``mcap``), found through
the ament index like ``ros2 run``, so signals (Ctrl-C, SIGTERM) reach them directly. ``info``
prints the summary rosbag2 prints, from ``qc_bag.bag_reader``.
"""

import argparse
import os
import sys

from qc_ros2cli.cli import CliError, add_verbs
from qc_ros2cli.run import executable_path

RECORD_PACKAGE = 'qc_bag'
RECORD_EXECUTABLE = 'record'
PLAY_EXECUTABLE = 'replay'
REINDEX_EXECUTABLE = 'reindex'


def register(commands):
    """Add ``bag`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'bag', help='Various rosbag related sub-commands',
        description='Various rosbag related sub-commands')
    verbs = add_verbs(parser)
    _add_forwarding_verb(verbs, 'record', 'Record ROS data to a bag', RECORD_EXECUTABLE,
                         'topics and options, passed to the recorder')
    _add_forwarding_verb(verbs, 'play', 'Play back ROS data from a bag', PLAY_EXECUTABLE,
                         'bag path and options, passed to the player')
    _add_forwarding_verb(verbs, 'reindex', 'Reconstruct metadata file for a bag',
                         REINDEX_EXECUTABLE, 'bag path and options, passed to the reindexer')
    info = verbs.add_parser(
        'info', help='Print information about a bag to the screen',
        description='Print information about a bag to the screen')
    info.add_argument('bag_path', help='Bag to open')
    info.add_argument('-s', '--storage', default='mcap', choices=['mcap'],
                      help="Storage implementation of bag (only 'mcap').")
    info.add_argument('-t', '--topic-name', action='store_true',
                      help='Only display topic names.')
    info.set_defaults(func=info_verb)


def _add_forwarding_verb(verbs, name, summary_text, executable, what):
    """A verb that execs qc_bag's ``executable`` with every argument ('-a', '-h' too)."""
    verb = verbs.add_parser(
        name, help=summary_text, add_help=False, prefix_chars='+',
        description=f'{summary_text} (storage mcap); options as the `{executable}` '
                    f'executable of qc_bag (`ros2 bag {name} -h`).')
    verb.add_argument('argv', nargs=argparse.REMAINDER, help=what)
    verb.set_defaults(func=lambda args: _exec(executable, args.argv))


def info_verb(args):
    """Print the bag's summary as ``ros2 bag info`` does."""
    try:
        from qc_bag.bag_reader import is_service_event_topic, open_bag, summary
    except ImportError as e:
        raise CliError(f'cannot read bags: {e} (source install/setup.bash first)') from None
    try:
        bag = open_bag(args.bag_path)
    except ValueError as e:
        raise CliError(str(e)) from None
    if args.topic_name:
        for name, topic in bag.topics.items():
            if not is_service_event_topic(name, topic.type):
                print(name)
    else:
        print(summary(bag))
    if bag.truncated:  # rosbag2 prints no such line; without it the counts above mislead
        print(f'Warning: {bag.path} is truncated: {bag.truncation}', file=sys.stderr)
    return 0


def _exec(executable, argv):
    path = executable_path(RECORD_PACKAGE, executable)
    command = [path, *argv]
    try:
        os.execv(command[0], command)
    except OSError as e:
        raise CliError(f"Failed to execute '{command[0]}': {e.strerror}") from None
