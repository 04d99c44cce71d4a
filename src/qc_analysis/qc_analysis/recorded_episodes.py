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

Where recorded, an episode also has the force the actuator applied (``<ns>/actuator_applied``),
the plant's sensor readings (``<ns>/sensors``), the controller's state estimate
(``<ns>/state_estimate``) and the time its wheel spent off the ground (the ``finished``
report's ``time_airborne``); each is taken at the ``state`` stamps, NaN where missing, and a bag
without them reads as before. These topics are split into episodes at stamp 0 as ``state`` is;
since a controller publishes an estimate only in the runs that use one, a topic with fewer
episodes than ``state`` has its episodes matched to the ``state`` episode during which they
were received.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np

from qc_bag.bag_reader import open_bag
from qc_common.cdr import decode_joint_state
from qc_common.episode import EpisodeFinished, EpisodeStarted, parse_settings, parse_status
from qc_common.topics import ACTUATOR_NAMES, JOINT_STATE_TYPE_NAME, STATE_NAMES
from qc_model.conventions import SENSOR_NAMES, StateConvention, parse_convention
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.vehicle import vehicle_from_parameters
from qc_road.profiles import RoadProfile

__all__ = ['RecordedEpisode', 'read_episodes']

_STATE, _FORCE, _STATUS, _SETTINGS = ('state', 'actuator_force', 'episode_status',
                                      'episode_settings')
_APPLIED, _SENSORS, _ESTIMATE = 'actuator_applied', 'sensors', 'state_estimate'
_STRING_TYPE = 'std_msgs/msg/String'


class _Sample(NamedTuple):
    """One decoded JointState message of a bag."""

    stamp: int        # its header stamp [ns]
    message: object   # DecodedJointState
    log_time: int     # when the recorder received it [ns]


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
        The bag's files hold less than was written to it (``bag_truncation`` says why).
    applied_force : ndarray, shape (n,) or None
        The force the actuator applied over the step that ended at each state [N], after its
        force limit and lag (so with an ideal actuator the previous state's ``force``); NaN
        where none was recorded (everywhere in a bag without ``actuator_applied``).
    sensors : ndarray, shape (n, 3) or None
        The plant's sensor readings at each state: body_acceleration z1'' [m/s^2],
        wheel_acceleration z2'' [m/s^2], suspension_deflection z1 - z2 [m]; NaN rows where
        missing, None if the episode has none.
    estimate_positions, estimate_velocities : ndarray, shape (n, 3) or None
        The controller's state estimate at each state: heights above the road under the wheel
        z1 - zr, z2 - zr, 0 [m] and rates z1', z2', zr' [m/s]; NaN rows where missing, None if
        the episode has none (its controller used the true state).
    time_airborne : float or None
        How long the wheel was off the ground [s], from the ``finished`` report; None if not
        reported (no such report, or a plant from before it reported this).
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
    bag_truncation: str = ''
    applied_force: object = None
    sensors: object = None
    estimate_positions: object = None
    estimate_velocities: object = None
    time_airborne: object = None

    def node_parameters(self, node: str) -> dict:
        """The recorded parameters of ``node`` (road, plant or controller); {} if none."""
        return dict(self.settings.nodes.get(node, {})) if self.settings else {}

    @property
    def actuator_options(self):
        """The plant's force limit, lag and lift-off (ActuatorTyreOptions; off where not
        recorded)."""
        return ActuatorTyreOptions.from_parameters(self.node_parameters('plant'))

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
    def law(self) -> str:
        """The controller's ``law`` (``state_feedback``, the default, where not recorded)."""
        return self.node_parameters('controller').get('law', 'state_feedback')

    @property
    def gains(self):
        """The ``K`` of the run's ``u = -K x`` (ndarray (4,)); None if not recorded, or if
        the run's ``law`` is another (a law that designs for the car leaves ``gains`` unused)."""
        gains = self.node_parameters('controller').get('gains')
        if gains is None or self.law != 'state_feedback':
            return None
        return np.asarray(gains, dtype=float)

    @property
    def external_controller(self):
        """``(node name, its double parameters)`` of a controller of the user's own that ran
        the episode (the main job's ``--controllers external:NODE``), or None."""
        name = (self.settings.extra or {}).get('external_controller') if self.settings else None
        if not name:
            return None
        values = {key: value for key, value in self.node_parameters(name).items()
                  if isinstance(value, float) and not isinstance(value, bool)}
        return name, values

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


def _segments(samples):
    """Split ``[_Sample]`` into episodes at every return to stamp 0; of repeated stamp-0 copies
    keep the last, and drop anything not newer than its predecessor."""
    segments = []
    for sample in samples:
        if sample.stamp == 0:
            if segments and len(segments[-1]) == 1 and segments[-1][0].stamp == 0:
                segments[-1][0] = sample  # the plant's repeat of state 0
            else:
                segments.append([sample])
        elif segments and sample.stamp > segments[-1][-1].stamp:
            segments[-1].append(sample)
    return segments


def _paired(segments, state_segments):
    """{index of a ``state`` episode: its segment of another topic}. As many segments as
    episodes pair in order; otherwise (a topic only some runs have, like an estimate) each goes
    to the episode it was received during: the one whose receive times are nearest its median
    receive time."""
    if len(segments) == len(state_segments) or not segments:
        return dict(enumerate(segments))
    spans = [(min(s.log_time for s in states), max(s.log_time for s in states))
             for states in state_segments]
    paired = {}
    for segment in segments:
        middle = float(np.median([s.log_time for s in segment]))
        gaps = [max(first - middle, middle - last, 0.0) for first, last in spans]
        paired[int(np.argmin(gaps))] = segment
    return paired


def _well_formed(samples, names, field):
    """The samples whose message has ``names`` and one value each in ``field`` (others are
    foreign or torn: skipped)."""
    return [s for s in samples
            if s.message.name == names and len(getattr(s.message, field)) == len(names)]


def _aligned(stamps, segment, field, width):
    """``(n, width)``: ``field`` of the message of ``segment`` stamped like each of ``stamps``,
    NaN where none is; None without a segment."""
    if segment is None:
        return None
    if not segment:
        return np.full((len(stamps), width), math.nan)
    by_stamp = {s.stamp: getattr(s.message, field) for s in segment}
    nan = (math.nan,) * width
    return np.array([by_stamp.get(stamp, nan) for stamp in stamps],
                    dtype=float).reshape(-1, width)


def _set_topics(bag, namespace):
    """The names of a set's topics that the bag holds with the expected types."""
    wanted = {_STATE: JOINT_STATE_TYPE_NAME, _FORCE: JOINT_STATE_TYPE_NAME,
              _STATUS: _STRING_TYPE, _SETTINGS: _STRING_TYPE,
              _APPLIED: JOINT_STATE_TYPE_NAME, _SENSORS: JOINT_STATE_TYPE_NAME,
              _ESTIMATE: JOINT_STATE_TYPE_NAME}
    return [_topic(namespace, name) for name, type_name in wanted.items()
            if getattr(bag.topics.get(_topic(namespace, name)), 'type', None) == type_name]


def _strings(messages):
    """The ``data`` of std_msgs/String CDR messages (``[(log_time_ns, bytes)]``), in order."""
    texts = []
    for _, data in messages:
        # CDR string: 4-byte encapsulation, uint32 length (with the NUL), bytes
        length = int.from_bytes(data[4:8], 'little' if data[1] == 1 else 'big')
        texts.append(bytes(data[8:8 + length - 1]).decode('utf-8', errors='replace'))
    return texts


def _joint_states(messages, topic=None):
    """A _Sample of each message (``[(log_time_ns, bytes)]``); with ``topic`` (a ``state`` or
    ``state_estimate`` topic) a message whose names or array lengths are not the contract's
    raises ValueError naming what it has."""
    decoded = []
    for log_time, data in messages:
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
        decoded.append(_Sample(message.stamp_ns, message, log_time))
    return decoded


def _set_episodes(bag, namespace, by_topic):
    """The episodes of the set in ``namespace``; ``by_topic``: {topic: [CDR bytes]}."""
    def messages(name):
        return by_topic.get(_topic(namespace, name), [])

    state_segments = _segments(_joint_states(messages(_STATE), _topic(namespace, _STATE)))
    force_segments = _segments(_joint_states(messages(_FORCE)))
    applied = _paired(_segments(_well_formed(_joint_states(messages(_APPLIED)), ACTUATOR_NAMES,
                                             'effort')), state_segments)
    sensors = _paired(_segments(_well_formed(_joint_states(messages(_SENSORS)), SENSOR_NAMES,
                                             'position')), state_segments)
    estimates = _paired(_segments(_joint_states(messages(_ESTIMATE),
                                                _topic(namespace, _ESTIMATE))), state_segments)
    statuses = []
    for text in _strings(messages(_STATUS)):
        try:
            statuses.append(parse_status(text))
        except ValueError:
            continue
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
            forces = {s.stamp: s.message.effort[0] for s in force_segments[index]
                      if s.message.effort}
        stamps = [s.stamp for s in segment]
        applied_force = _aligned(stamps, applied.get(index, []), 'effort', 1)
        estimate = estimates.get(index)
        episodes.append(RecordedEpisode(
            bag=bag.path, namespace=namespace, name=name,
            time=np.array(stamps, dtype=float) * 1e-9,
            positions=np.array([s.message.position for s in segment],
                               dtype=float).reshape(-1, 3),
            velocities=np.array([s.message.velocity for s in segment],
                                dtype=float).reshape(-1, 3),
            force=np.array([forces.get(stamp, np.nan) for stamp in stamps], dtype=float),
            started=started, finished=finishes.get(name) if started else None,
            settings=settings.get(name), bag_truncated=bag.truncated,
            bag_truncation=bag.truncation,
            applied_force=applied_force[:, 0],
            sensors=_aligned(stamps, sensors.get(index), 'position', 3),
            estimate_positions=_aligned(stamps, estimate, 'position', 3),
            estimate_velocities=_aligned(stamps, estimate, 'velocity', 3),
            time_airborne=getattr(finishes.get(name) if started else None, 'time_airborne',
                                  None)))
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
    for topic, _, log_time, data in bag.messages(topics=wanted):
        by_topic.setdefault(topic, []).append((log_time, data))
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
        warnings.append(f'{path} is truncated ({own[0].bag_truncation}): '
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
