"""Episode messages: how a run is started and how its end is reported, as plain data.

An episode is started by a ``std_msgs/msg/String`` on ``start_episode`` whose ``data`` is the
episode's name (any text; empty lets the plant choose one), and ended early by one on
``stop_episode`` (``data``: its name, or empty for whichever is running). The plant reports on
``episode_status`` (``std_msgs/msg/String``, JSON in ``data``)::

    {"episode": "run1", "event": "started", "dt": 0.001, "duration": 5.0,
     "episode_id": "3f2a9c0d1b7e", "car": {...}}
    {"episode": "run1", "event": "finished", "outcome": "done", "steps": 5000, "states": 5001,
     "sim_time": 5.0, "wall_time": 1.42, "reason": "", "time_airborne": 0.0}

A name is at most ``MAX_EPISODE_NAME`` characters: the plant drops a longer start request with
a warning (the episode running goes on), since names are logged, recorded and reported with
every episode.

``car`` is the car the plant runs the episode with, so that a controller designs for it
without being told twice: ``vehicle`` (the six physical parameters), ``force_limit`` [N],
``actuator_time_constant`` [s], ``tire_lift_off``, ``actuator`` (``active`` or ``semi_active``)
and its ``damping_range`` [N s/m], ``road_input`` and ``lookahead_steps`` (the road samples
ahead on ``road_lookahead``); absent from an older plant's report (None).

``episode_id`` is unique to each start (names may repeat); the road tags its samples for the
episode with it (``header.frame_id``), so none is taken into another episode.

``steps`` counts the integration steps done; ``states`` the ``state`` messages published
(k = 0 .. steps, so ``steps + 1``, less a last state that overflowed and so was not published).
``time_airborne`` is the sim time the wheel spent off the road [s] (0 unless the plant's
``tire_lift_off`` is on; a report without it, from an older plant, reads as None: unknown).

A controller whose law designs for the car (``preview_lq``, ``mpc``) adds its own report on
``episode_status`` once the plant's end report is in, for the steps it answered::

    {"episode": "run1", "event": "law", "episode_id": "3f2a9c0d1b7e", "law": "mpc",
     "steps": 5001, "fallbacks": 0}

``fallbacks``: the steps whose MPC solve failed or was late (``mpc_time_limit``), answered by
the preview LQ instead (0 for ``preview_lq``).
"""

from dataclasses import asdict, dataclass
import enum
import json
import math

__all__ = ['MAX_EPISODE_NAME', 'EpisodeFinished', 'EpisodeSettings', 'EpisodeStarted', 'LawReport',
           'Outcome', 'RoadRequest', 'episode_name_error', 'parse_road_request', 'parse_settings',
           'parse_status']

MAX_EPISODE_NAME = 200
"""Longest episode name a start request may give [characters]."""


def episode_name_error(name: str) -> str:
    """Why ``name`` cannot name an episode ('' if it can)."""
    if len(name) > MAX_EPISODE_NAME:
        return (f'an episode name of {len(name)} characters (beginning {name[:32]!r}); at most '
                f'{MAX_EPISODE_NAME} are allowed')
    return ''


class Outcome(enum.Enum):
    """How an episode ended."""

    DONE = 'done'                    # ran for its whole duration
    DIVERGED = 'diverged'            # a state left the divergence bound
    INPUT_TIMEOUT = 'input_timeout'  # the force or road sample for a step never came
    PREEMPTED = 'preempted'          # a new start request arrived first
    STOPPED = 'stopped'              # a stop request ended it (how a duration-0 run ends)


@dataclass(frozen=True)
class EpisodeStarted:
    """The plant began an episode: sim time 0, from rest at static equilibrium."""

    episode: str
    dt: float
    duration: float
    episode_id: str
    event: str = 'started'
    car: dict = None  # what the plant runs the episode with (see the module's docstring)

    def to_json(self) -> str:
        fields = asdict(self)
        if self.car is None:
            del fields['car']
        return json.dumps(fields)


@dataclass(frozen=True)
class EpisodeFinished:
    """The plant ended an episode after ``steps`` integration steps."""

    episode: str
    outcome: Outcome
    steps: int
    states: int
    sim_time: float
    wall_time: float
    reason: str = ''
    time_airborne: object = None  # float [s]; None: not reported (a plant from before)
    episode_id: str = ''  # the start report's ('' for an episode refused before its start)
    event: str = 'finished'

    def to_json(self) -> str:
        fields = asdict(self)
        fields['outcome'] = self.outcome.value
        return json.dumps(fields)


@dataclass(frozen=True)
class LawReport:
    """A controller's account of an episode it answered with a law designed for the car:
    ``steps`` answered, ``fallbacks`` of them by the preview LQ in the MPC's place."""

    episode: str
    episode_id: str
    law: str
    steps: int
    fallbacks: int
    event: str = 'law'

    def to_json(self) -> str:
        return json.dumps(asdict(self))


def parse_status(text: str):
    """Parse an ``episode_status`` payload into EpisodeStarted, EpisodeFinished or LawReport.

    Raises
    ------
    ValueError
        If the text is not a status message this module writes.
    """
    try:
        fields = json.loads(text)
        event = fields.get('event')
        if event == 'started':
            car = fields.get('car')
            return EpisodeStarted(str(fields['episode']), float(fields['dt']),
                                  float(fields['duration']), str(fields['episode_id']),
                                  car=car if isinstance(car, dict) else None)
        if event == 'finished':
            return EpisodeFinished(str(fields['episode']), Outcome(fields['outcome']),
                                   int(fields['steps']), int(fields['states']),
                                   float(fields['sim_time']),
                                   float(fields['wall_time']), str(fields.get('reason', '')),
                                   _seconds_or_none(fields.get('time_airborne')),
                                   str(fields.get('episode_id', '')))
        if event == 'law':
            return LawReport(str(fields['episode']), str(fields['episode_id']),
                             str(fields['law']), int(fields['steps']), int(fields['fallbacks']))
    except (TypeError, KeyError, AttributeError, ValueError, OverflowError) as exc:
        raise ValueError(f'malformed episode status {text!r}: {exc}') from None
    raise ValueError(f'episode status {text!r} has unknown event {event!r}; '
                     "allowed: 'started', 'finished', 'law'")


def _seconds_or_none(value):
    """A reported time [s] as a finite float, or None if absent or not one."""
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class RoadRequest:
    """The plant asks the road for its samples up to step ``until_step`` of an episode.

    Sent on ``road_request`` (``std_msgs/msg/String``, JSON) when an episode starts and whenever
    fewer than half the plant's ``road_preview`` samples are left ahead, so the road is woken a
    few times per hundred steps instead of every step. Self-contained (one writer, in order): a
    new ``episode_id`` tells the road to start over from step 0 with its current parameters and
    to tag the samples with that id::

        {"episode_id": "3f2a9c0d1b7e", "dt_ns": 1000000, "until_step": 32}
    """

    episode_id: str
    dt_ns: int
    until_step: int

    def to_json(self) -> str:
        return json.dumps(asdict(self))


def parse_road_request(text: str) -> RoadRequest:
    """Parse a ``road_request`` payload; ValueError if it is not one."""
    try:
        fields = json.loads(text)
        request = RoadRequest(str(fields['episode_id']), int(fields['dt_ns']),
                              int(fields['until_step']))
    except (TypeError, KeyError, ValueError, AttributeError, OverflowError) as exc:
        raise ValueError(f'malformed road request {text!r}: {exc}') from None
    if not (request.dt_ns > 0 and request.until_step >= 0):
        raise ValueError(f'road request {text!r} needs dt_ns > 0 and until_step >= 0')
    return request


@dataclass(frozen=True)
class EpisodeSettings:
    """How an episode was set up: every parameter of each node, as whoever ran it read them just
    before the start. Sent on ``episode_settings`` (``std_msgs/msg/String``, JSON, transient
    local) so a bag alone says how each of its episodes was made::

        {"episode": "pothole_lqr_absolute", "namespace": "/sil",
         "nodes": {"road": {"profile": "pothole", ...}, "plant": {"vehicle": "table1", ...},
                   "controller": {"gains": [291.6, ...], ...}},
         "extra": {"seed": 7}}

    ``extra`` holds what the runner adds (a tuner's seed and iteration, a command line).
    """

    episode: str
    namespace: str
    nodes: dict
    extra: dict

    def to_json(self) -> str:
        def plain(value):  # parameter arrays come as array.array or numpy arrays
            if isinstance(value, (str, bool, int, float)) or value is None:
                return value
            return [plain(v) for v in value]

        nodes = {node: {name: plain(value) for name, value in params.items()}
                 for node, params in self.nodes.items()}
        return json.dumps({'episode': self.episode, 'namespace': self.namespace,
                           'nodes': nodes, 'extra': self.extra})


def parse_settings(text: str) -> EpisodeSettings:
    """Parse an ``episode_settings`` payload; ValueError if it is not one."""
    try:
        fields = json.loads(text)
        settings = EpisodeSettings(str(fields['episode']), str(fields.get('namespace', '')),
                                   dict(fields['nodes']), dict(fields.get('extra', {})))
        if not all(isinstance(params, dict) for params in settings.nodes.values()):
            raise ValueError('every node\'s settings must be an object')
    except (TypeError, KeyError, ValueError, AttributeError) as exc:
        raise ValueError(f'malformed episode settings {text[:200]!r}: {exc}') from None
    return settings
