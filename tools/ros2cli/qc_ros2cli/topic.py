"""``ros2 topic list|info|type|find|echo|hz|bw|pub``: parsers, ``list``, ``info``, ``type``
and ``find``.

``echo``, ``hz``, ``bw`` and ``pub`` live in their own modules.
"""

import time

from qc_ros2cli import bw, echo, hz, pub
from qc_ros2cli.cli import CliError, add_verbs
from qc_ros2cli.ros import (
    DEFAULT_TIMEOUT,
    CliNode,
    add_node_arguments,
    expand_topic,
    spin_for,
    spin_until,
    topic_names_and_types,
    topic_types,
)


def register(commands):
    """Add ``topic`` and its verbs to the ``ros2`` sub-command parsers."""
    parser = commands.add_parser(
        'topic', help='Various topic related sub-commands',
        description='Various topic related sub-commands')
    # ros2topic/command/topic.py; a verb with its own copy (list, find) sets it itself
    parser.add_argument(
        '--include-hidden-topics', action='store_true', help='Consider hidden topics as well')
    verbs = add_verbs(parser)

    list_ = verbs.add_parser(
        'list', help='Output a list of available topics',
        description='Output a list of available topics')
    list_.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the topic type')
    list_.add_argument(
        '-c', '--count-topics', action='store_true',
        help='Only display the number of topics discovered')
    list_.add_argument(
        '--include-hidden-topics', '-a', '--all', action='store_true',
        help='Consider hidden topics as well')
    list_.add_argument(
        '-v', '--verbose', action='store_true', help='List full details about each topic')
    add_node_arguments(list_)
    list_.set_defaults(func=list_verb)

    info = verbs.add_parser(
        'info', help='Print information about a topic',
        description='Print information about a topic')
    add_node_arguments(info)
    info.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    info.add_argument(
        '--verbose', '-v', action='store_true',
        help='Prints detailed information like the node name, node namespace, topic type, '
             'topic type hash, GUID, and QoS Profile of the publishers and subscribers to '
             'this topic')
    info.set_defaults(func=info_verb)

    type_ = verbs.add_parser(
        'type', help="Print a topic's type", description="Print a topic's type")
    add_node_arguments(type_)
    type_.add_argument(
        'topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    type_.set_defaults(func=type_verb)

    find = verbs.add_parser(
        'find', help='Output a list of available topics of a given type',
        description='Output a list of available topics of a given type')
    add_node_arguments(find)
    find.add_argument(
        'topic_type',
        help="Name of the ROS topic type to filter for (e.g. 'std_msg/msg/String')")
    find.add_argument(
        '-c', '--count-topics', action='store_true',
        help='Only display the number of topics discovered')
    find.add_argument(
        '--include-hidden-topics', action='store_true', help='Consider hidden topics as well')
    find.set_defaults(func=find_verb)

    echo.add_parser(verbs)
    hz.add_parser(verbs)
    bw.add_parser(verbs)
    pub.add_parser(verbs)


def list_verb(args):
    """Print the topic names (``-t``: with types; ``-v``: with publisher/subscriber counts)."""
    with CliNode(args) as node:
        spin_for(node, args.spin_time)
        topics = topic_names_and_types(node, args.include_hidden_topics)
        counts = {name: (node.count_publishers(name), node.count_subscribers(name))
                  for name, _ in topics}
    if args.count_topics:
        print(len(topics))
    elif args.verbose:
        for index, (title, word) in enumerate((('Published', 'publisher'),
                                               ('Subscribed', 'subscriber'))):
            print(f'{title} topics:')
            for name, types in topics:
                count = counts[name][index]
                if count:
                    plural = 's' if count > 1 else ''
                    print(f" * {name} [{', '.join(types)}] {count} {word}{plural}")
            print()
    else:
        for name, types in topics:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def info_verb(args):
    """Print a topic's type and its publisher and subscription counts (waits for the topic).

    ``-v`` adds every endpoint as rclpy's TopicEndpointInfo prints itself, each line followed by
    a blank one, as ros2topic/verb/info.py does.
    """
    line_end = '\n\n' if args.verbose else '\n'
    with CliNode(args) as node:
        name = expand_topic(node, args.topic_name)
        start = time.monotonic()
        if not spin_until(node, lambda: topic_types(node, name), DEFAULT_TIMEOUT):
            raise CliError(f"Unknown topic '{args.topic_name}'")
        spin_for(node, args.spin_time - (time.monotonic() - start))  # for complete counts
        types = topic_types(node, name)
        print(f'Type: {types[0] if len(types) == 1 else types}', end=line_end)
        for kind, count, endpoints in (
                ('Publisher', node.count_publishers, node.get_publishers_info_by_topic),
                ('Subscription', node.count_subscribers, node.get_subscriptions_info_by_topic)):
            print(f'{kind} count: {count(name)}', end=line_end)
            if args.verbose:
                for endpoint in endpoints(name):
                    print(endpoint, end=line_end)
    return 0


def type_verb(args):
    """Print each type of the topic named exactly ``topic_name``; status 1, silent, if unknown.

    As ros2topic/verb/type.py, with the topic looked for until ``--spin-time`` has passed.
    """
    def types():
        return dict(topic_names_and_types(node, args.include_hidden_topics)).get(args.topic_name)

    with CliNode(args) as node:
        spin_until(node, types, args.spin_time)
        found = types()
    if found is None:
        return 1
    for topic_type in found:
        print(topic_type)
    return 0


def find_verb(args):
    """Print the topics that have the type ``topic_type`` (or their number with ``-c``)."""
    with CliNode(args) as node:
        spin_for(node, args.spin_time)
        topics = [name for name, types in topic_names_and_types(node, args.include_hidden_topics)
                  if args.topic_type in types]
    if args.count_topics:
        print(len(topics))
    else:
        for name in topics:
            print(name)
    return 0
