"""``ros2 run qc_live live``: a node set's topics, live, over the Foxglove WebSocket protocol.

    ros2 run qc_live live [--ros-args -p namespace:=/car0 -p port:=8765 -p address:=127.0.0.1]

Each topic of ``qc_live.channels.live_topics`` becomes a channel once a publisher of it is in
the graph (so ``sensors`` and the other optional streams appear when they exist). A channel is
named by the fully qualified topic, has encoding ``cdr`` and the ``ros2msg`` definition of its
type, and carries each message's bytes exactly as they were on the wire, nothing re-encoded.

The messages come from the plant's stream tap (``stream_tap``, ``qc_common.tap``): batches of
the copies the plant keeps of what it sends and takes, published only while this node reads
the tap, which it does only while some client subscribes to a channel. Reading the seven topics
themselves would add a DDS reader to every writer on the lock-step's critical path and wake
this process for every message (about 30 % of the loop's rate here); the tap costs the loop a
list append per message and one write per ``BATCH_SEC``. A message's log time is the plant's
wall clock when it sent or took it (ns since the epoch), not its header stamp: the stamps are
simulation time, which restarts at 0 each episode. The tap holds ``sensors`` and
``actuator_applied`` while the plant writes them anyway (someone reads them, or its bag records
them): a viewer never makes the loop compute more.

The SDK keeps a queue per client and drops the oldest messages of a client that reads too
slowly (``qc_live.server``): a slow or stalled viewer never holds up this node, nor the loop.
Bad parameters (port out of range, an address that cannot be bound, a port in use) exit 2 with
one line.
"""

from rclpy.node import Node
from std_msgs.msg import UInt8MultiArray

from qc_common.node_main import run_node
from qc_common.params import declare
from qc_common.qos import EPISODE_QOS
from qc_common.tap import decode_batch
from qc_live import server
from qc_live.channels import live_topics, open_channel, tap_topic

__all__ = ['LiveNode', 'SERVING', 'STREAMING', 'main']

DISCOVERY_SEC = 0.2
"""How often the node looks for new publishers and for channels clients (un)subscribed [s]."""
SERVING = 'Serving the Foxglove WebSocket protocol at'
"""What the log says, followed by the URL (with the real port when 0 was asked)."""
STREAMING = 'Streaming'
"""What the log says, followed by the topic, once a client's channel is fed by the tap."""


def declare_live_parameters(node) -> tuple:
    """Declare the live view's parameters on ``node``: ``(namespace, address, port)``."""
    namespace = declare(node, 'namespace', '',
                        'the node set whose topics are served ("": the root, /car0, ...)',
                        read_only=True)
    address = declare(node, 'address', '127.0.0.1',
                      'address the WebSocket server listens on (127.0.0.1: this host only)',
                      read_only=True)
    port = declare(node, 'port', 8765,
                   'port the WebSocket server listens on (0: a free one, said in the log)',
                   low=0, high=65535, read_only=True)
    return namespace, address, port


class LiveNode(Node):
    """Serves the set's topics to Foxglove clients from the plant's stream tap."""

    def __init__(self, hot_group):
        super().__init__('live')
        namespace, address, port = declare_live_parameters(self)
        self._hot_group = hot_group
        self._topics = {topic.name: topic for topic in live_topics(namespace)}
        self._tap_name = tap_topic(namespace)
        self._channels = {}  # topic name -> foxglove channel, once a publisher appeared
        self._tap = None     # the tap's subscription, while a client subscribes
        self._streaming = set()
        self._warned = set()
        self._server = server.start(address, port, f'qc_live {namespace or "/"}')
        self.get_logger().info(f'{SERVING} {server.url(address, self._server.port)} '
                               f'(topics of {namespace or "/"})')
        self._discover()
        self.create_timer(DISCOVERY_SEC, self._discover)

    def _discover(self):
        self._advertise_new()
        self._follow_clients()

    def _advertise_new(self):
        """A channel for each topic that now has a publisher (of the expected type)."""
        known = dict(self.get_topic_names_and_types())
        for topic in self._topics.values():
            if topic.name in self._channels or topic.name not in known:
                continue
            if known[topic.name] != [topic.type_name]:
                self._warn_once(topic.name, f'{topic.name} carries {known[topic.name]}, not '
                                            f'{topic.type_name}: not served')
                continue
            self._channels[topic.name] = open_channel(topic)
            self.get_logger().info(f'Advertised {topic.name} ({topic.type_name})')

    def _follow_clients(self):
        """Read the tap while some client subscribes to a channel, and only then."""
        watched = {name for name, channel in self._channels.items() if channel.has_sinks()}
        if watched and self._tap is None:
            self._tap = self.create_subscription(
                UInt8MultiArray, self._tap_name, self._on_batch, EPISODE_QOS,
                callback_group=self._hot_group, raw=True)
        elif not watched and self._tap is not None:
            self.destroy_subscription(self._tap)
            self._tap = None
            self._streaming.clear()
            self.get_logger().info('No client reads a channel now: stopped reading the tap')
        if self._tap is not None and self._tap.get_publisher_count() >= 1:
            for name in sorted(watched - self._streaming):
                self.get_logger().info(f'{STREAMING} {name}')
            self._streaming = watched

    def _on_batch(self, data):
        try:
            entries = decode_batch(data)
        except ValueError as exc:
            self.get_logger().warning(f'dropped a {self._tap_name} message: {exc}',
                                      throttle_duration_sec=1.0)
            return
        channels = self._channels
        for topic, log_time, payload in entries:
            channel = channels.get(topic)
            if channel is not None:
                channel.log(payload, log_time=log_time)

    def _warn_once(self, key, text):
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def destroy_node(self):
        self._server.stop()  # its clients are disconnected
        super().destroy_node()


def main(args=None):
    """Entry point of ``ros2 run qc_live live``; returns the exit status."""
    return run_node(LiveNode, args, declare=declare_live_parameters)


if __name__ == '__main__':
    raise SystemExit(main())
