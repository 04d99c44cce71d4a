"""Named QoS profiles, one per kind of topic, so every node and tool agrees on them."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['EPISODE_QOS', 'LATCHED_QOS', 'SETTINGS_QOS', 'STATUS_PUBLISHER_QOS',
           'STREAM_PUBLISHER_QOS', 'STREAM_QOS', 'TRAJECTORY_QOS']

# Lock-step data (road_profile, state, actuator_force, /clock). Reliable, and deep enough that a
# recorder or test subscriber on a loaded machine may lag the loop by seconds (at 1 kHz) without
# losing a sample; the loop itself never has more than a road preview in flight.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

# What the nodes publish the lock-step streams with: the same, but transient local, so a reader
# that matches late (a recorder started just before an episode, when discovery takes seconds)
# still gets every sample still held. Readers that ask for volatile, like the nodes themselves,
# get no history and are unaffected.
STREAM_PUBLISHER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_QOS.depth,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Episode start requests and status reports: rare, every one matters.
EPISODE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)

# What the plant reports episode status with: transient local, so a recorder whose reader the
# plant's writer matches late (discovery is one-sided) still gets every report. Start and stop
# requests stay volatile: a plant that joins late must not act on old requests.
STATUS_PUBLISHER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=EPISODE_QOS.depth,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Last-value topics a late joiner must still see (best gains, run settings).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

# Episode settings (every node's parameters, once per episode): kept for a recorder that joins
# late, for as many episodes as a main job or a tuner iteration runs.
SETTINGS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)

# An ended episode's trajectory (one message per episode, up to megabytes): every one matters to
# a reader matched when it is sent, none is replayed to a later one (it would be another run's).
TRAJECTORY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
