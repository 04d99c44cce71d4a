"""The episodes a bag holds, as arrays, with the settings they were run with (ROS-free).

    for episode in read_episodes('recordings/sil_2026_12_14-22_30_00'):
        episode.name, episode.time, episode.positions, episode.force, episode.vehicle

A node set's topics are found by their names (``<ns>/state``, ``<ns>/actuator_force``,
``<ns>/episode_status``, ``<ns>/episode_settings``), so a bag of several sets side by side gives
the episodes of each. Episodes are told apart by the ``state`` stamps: every episode starts at
sim time 0 (the plant repeats state 0 until it is answered; the last copy is kept). The n-th
episode of a set is the n-th ``started`` report on ``episode_status``, which gives its name;
its settings are the last ``episode_settings`` message with that name. A bag without status or
settings (a user's ``ros2 bag record state``) still gives its episodes, named by their order,
with no settings.
"""

from dataclasses import dataclass
import math

import numpy as np

from qc_bag.bag_reader import open_bag
from qc_common.cdr import decode_joint_state
from qc_common.episode import EpisodeFinished, EpisodeStarted, parse_settings, parse_status
from qc_common.topics import JOINT_STATE_TYPE_NAME, STATE_NAMES
from qc_model.conventions import StateConvention, parse_convention
from qc_model.vehicle import vehicle_from_parameters
from qc_road.profiles import RoadProfile

__all__ = ['RecordedEpisode', 'read_episodes']

_STATE, _FORCE, _STATUS, _SETTINGS = ('state', 'actuator_force', 'episode_status',
                                      'episode_settings')
_STRING_TYPE = 'std_msgs/msg/String'


@dataclass(frozen=True)
class RecordedEpisode:
    """One episode of one node set, as recorded.

    Attributes
    ----------
    bag : str
        The bag it comes from.
    namespace : str
        The set's namespace (``/`` for none).
    name : str
        The episode's name (``episode <n>`` if the bag has no status reports).
    time : ndarray, shape (n,)
        Sim time of each recorded state [s].
    positions, velocities : ndarray, shape (n, 3)
        z1, z2, zr [m] and z1', z2', zr' [m/s].
    force : ndarray, shape (n,)
        The controller's force answered to each state [N] (NaN where none was recorded).
    started, finished : EpisodeStarted, EpisodeFinished or None
        The plant's reports, where recorded.
    settings : EpisodeSettings or None
        Every node's parameters for the episode, where recorded.
    bag_truncated : bool
        The bag ends in a torn record (its recorder was killed before closing it).
    """

    bag: str
    namespace: str
    name: str
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    force: np.ndarray
    started: object = None
    finished: object = None
    settings: object = None
    bag_truncated: bool = False

    def node_parameters(self, node: str) -> dict:
        """The recorded parameters of ``node`` (road, plant or controller); {} if none."""
        return dict(self.settings.nodes.get(node, {})) if self.settings else {}

    @property
    def vehicle(self):
        """The plant's car (VehicleParameters), or None if the settings are not recorded."""
        plant = self.node_parameters('plant')
        return vehicle_from_parameters(plant) if 'vehicle' in plant else None

    @property
    def road(self):
        """The road (RoadProfile), or None if the settings are not recorded."""
        road = self.node_parameters('road')
        return RoadProfile.from_parameters(road) if 'profile' in road else None

    @property
    def gains(self):
        """The controller's ``gains`` (ndarray (4,)), or None if not recorded."""
        gains = self.node_parameters('controller').get('gains')
        return None if gains is None else np.asarray(gains, dtype=float)

    @property
    def state_convention(self) -> StateConvention:
        name = self.node_parameters('controller').get('state_convention', 'absolute')
        return parse_convention(name)

    @property
    def dt(self) -> float:
        """The sample time [s]: the plant's report, else the first step of the record."""
        if self.started is not None:
            return self.started.dt
        return float(self.time[1] - self.time[0]) if self.time.size > 1 else math.nan


def describe_road(road: RoadProfile) -> str:
    """The road in a few words, e.g. ``pothole 0.1 m at 0.5 s``."""
    if road.profile == 'flat':
        return 'flat road'
    if road.profile == 'file':
        return f'recorded road {road.file} from {road.start_time:g} s'
    if road.profile == 'iso8608':
        return (f'ISO 8608 class {road.iso_class} at {road.speed:g} m/s (seed {road.seed}) from '
                f'{road.start_time:g} s')
    text = f'{road.profile} {road.amplitude:g} m'
    if road.profile == 'bump':
        text += f' over {road.length:g} s'
    if road.profile == 'rough':
        text += f' at {road.frequency:g} Hz'
    return text + f' from {road.start_time:g} s'


def _namespaces(bag):
    """Namespaces of the node sets in ``bag``: those with a JointState ``state`` topic."""
    found = []
    for name, info in bag.topics.items():
        head, _, tail = name.rpartition('/')
        if tail == _STATE and info.type == JOINT_STATE_TYPE_NAME:
            found.append(head or '/')
    return found


def _topic(namespace, name):
    return ('' if namespace == '/' else namespace) + '/' + name


def _segments(messages):
    """Split ``[(stamp_ns, decoded)]`` into episodes at every return to stamp 0; of repeated
    stamp-0 copies keep the last, and drop anything not newer than its predecessor."""
    segments = []
    for stamp, decoded in messages:
        if stamp == 0:
            if segments and len(segments[-1]) == 1 and segments[-1][0][0] == 0:
                segments[-1][0] = (stamp, decoded)  # the plant's repeat of state 0
            else:
                segments.append([(stamp, decoded)])
        elif segments and stamp > segments[-1][-1][0]:
            segments[-1].append((stamp, decoded))
    return segments


def _set_topics(bag, namespace):
    """The names of a set's topics that the bag holds with the expected types."""
    wanted = {_STATE: JOINT_STATE_TYPE_NAME, _FORCE: JOINT_STATE_TYPE_NAME,
              _STATUS: _STRING_TYPE, _SETTINGS: _STRING_TYPE}
    return [_topic(namespace, name) for name, type_name in wanted.items()
            if getattr(bag.topics.get(_topic(namespace, name)), 'type', None) == type_name]


def _strings(messages):
    """The ``data`` of std_msgs/String CDR messages, in order."""
    texts = []
    for data in messages:
        # CDR string: 4-byte encapsulation, uint32 length (with the NUL), bytes
        length = int.from_bytes(data[4:8], 'little' if data[1] == 1 else 'big')
        texts.append(bytes(data[8:8 + length - 1]).decode('utf-8', errors='replace'))
    return texts


def _joint_states(messages, topic=None):
    """(stamp_ns, DecodedJointState) of each message; with ``topic`` (a ``state`` topic) a
    message whose names or array lengths are not the contract's raises ValueError naming
    what it has."""
    decoded = []
    for data in messages:
        try:
            message = decode_joint_state(data)
        except ValueError:
            continue  # a torn or foreign message: not part of any episode
        if topic is not None and (message.name != STATE_NAMES or len(message.position) != 3
                                  or len(message.velocity) != 3):
            raise ValueError(f'{topic} has a message with names {list(message.name)}, '
                             f'{len(message.position)} positions and {len(message.velocity)} '
                             f'velocities; a state has names {list(STATE_NAMES)} with 3 '
                             'positions and 3 velocities')
        decoded.append((message.stamp_ns, message))
    return decoded


def _set_episodes(bag, namespace, by_topic):
    """The episodes of the set in ``namespace``; ``by_topic``: {topic: [CDR bytes]}."""
    def messages(name):
        return by_topic.get(_topic(namespace, name), [])

    state_segments = _segments(_joint_states(messages(_STATE), _topic(namespace, _STATE)))
    force_segments = _segments(_joint_states(messages(_FORCE)))
    statuses = []
    for text in _strings(messages(_STATUS)):
        try:
            statuses.append(parse_status(text))
        except ValueError:
            pass
    settings = {}
    for text in _strings(messages(_SETTINGS)):
        try:
            parsed = parse_settings(text)
        except ValueError:
            continue
        settings[parsed.episode] = parsed
    starts = [s for s in statuses if isinstance(s, EpisodeStarted)]
    finishes = {s.episode: s for s in statuses if isinstance(s, EpisodeFinished)}
    episodes = []
    for index, segment in enumerate(state_segments):
        started = starts[index] if index < len(starts) else None
        name = started.episode if started else f'episode {index + 1}'
        forces = {}
        if index < len(force_segments):
            forces = {stamp: m.effort[0] for stamp, m in force_segments[index] if m.effort}
        stamps = [stamp for stamp, _ in segment]
        episodes.append(RecordedEpisode(
            bag=bag.path, namespace=namespace, name=name,
            time=np.array(stamps, dtype=float) * 1e-9,
            positions=np.array([m.position for _, m in segment], dtype=float).reshape(-1, 3),
            velocities=np.array([m.velocity for _, m in segment], dtype=float).reshape(-1, 3),
            force=np.array([forces.get(stamp, np.nan) for stamp in stamps], dtype=float),
            started=started, finished=finishes.get(name) if started else None,
            settings=settings.get(name), bag_truncated=bag.truncated))
    return episodes


def read_episodes(path) -> list:
    """Every episode recorded in the bag (directory or ``.mcap``) at ``path``, set by set.

    Raises
    ------
    ValueError
        If ``path`` is not a readable bag, or it holds no ``state`` topic.
    """
    bag = open_bag(path)
    namespaces = _namespaces(bag)
    if not namespaces:
        raise ValueError(f"bag '{path}' has no sensor_msgs/msg/JointState 'state' topic; "
                         f'its topics: {", ".join(bag.topics) or "none"}')
    by_topic = {}  # one pass over the bag for every set's topics
    wanted = [topic for namespace in namespaces for topic in _set_topics(bag, namespace)]
    for topic, _, _, data in bag.messages(topics=wanted):
        by_topic.setdefault(topic, []).append(data)
    return [episode for namespace in namespaces
            for episode in _set_episodes(bag, namespace, by_topic)]


def recording_warnings(episodes) -> list:
    """What a reader of results from ``episodes`` must know: a bag cut short by a killed
    recorder (how many of its episodes are complete), and episodes with non-finite samples.
    One sentence each."""
    warnings = []
    truncated = {}
    for e in episodes:
        if e.bag_truncated:
            truncated.setdefault(e.bag, []).append(e)
    for path, own in truncated.items():
        complete = sum(e.finished is not None for e in own)
        warnings.append(f'{path} is truncated (its recorder was stopped before closing it): '
                        f'{complete} of its {len(own)} episodes are complete; the rest end at '
                        'their last recorded state')
    for e in episodes:
        bad = int(np.count_nonzero(~np.isfinite(e.positions).all(axis=1)
                                   | ~np.isfinite(e.velocities).all(axis=1)))
        if bad:
            warnings.append(f'{e.bag} {e.namespace} {e.name!r}: {bad} of its {len(e.time)} '
                            'states hold non-finite values (NaN or infinity); its metrics are '
                            'not meaningful')
    return warnings
