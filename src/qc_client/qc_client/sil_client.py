"""A Python API over one road + plant + controller set: set parameters, run episodes, get data.

``SilClient`` is what the main job, the tuner and the tests drive a set with; everything goes over
the middleware, exactly as between the nodes themselves::

    client = SilClient(node, spinner, namespace='/car1')
    client.wait_until_connected(timeout_sec=10.0)
    client.set_parameters('controller', {'gains': [300.0, 2900.0, -21000.0, -1900.0]})
    result = client.run_episode('trial_1')
"""

from dataclasses import dataclass
import itertools
import time

import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import String

from qc_client.end_reports import plant_end_report
from qc_common import topics
from qc_common.cdr import decode_expected, decode_joint_state, read_stamp_ns
from qc_common.episode import (
    EpisodeFinished,
    EpisodeSettings,
    Outcome,
    episode_name_error,
    parse_status,
)
from qc_common.qos import EPISODE_QOS, SETTINGS_QOS, STREAM_QOS, TRAJECTORY_QOS
from qc_common.trajectory_msg import TRAJECTORY_TYPE, read_trajectory

__all__ = ['EpisodeResult', 'SilClient', 'SilError']

NODE_NAMES = ('road', 'plant', 'controller')


class SilError(RuntimeError):
    """A set did not answer in time, or refused a request; the message says which and why."""


@dataclass(frozen=True)
class EpisodeResult:
    """One finished episode as received over the middleware.

    Attributes
    ----------
    status : EpisodeFinished
        The plant's report (outcome, steps, times).
    time : ndarray, shape (n,)
        Sim time of each state [s] (n = steps + 1).
    positions, velocities : ndarray, shape (n, 3)
        ``state`` message arrays: z1, z2, zr [m] and z1', z2', zr' [m/s].
    force : ndarray, shape (n,)
        The actuator force answered to each state [N] (NaN where none was received).
    """

    status: EpisodeFinished
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    force: np.ndarray

    @property
    def outcome(self) -> Outcome:
        return self.status.outcome


class SilClient:
    """Drive the set in ``namespace`` from ``node``, spun by ``spinner`` (a LockstepSpinner).

    The client's subscriptions join the spinner's hot group, so it keeps up with the loop. With
    ``collect=False`` it takes no ``state`` or ``actuator_force`` (episodes return only their
    status), so it adds no load to the loop; with ``forces=False`` it takes ``state`` only
    (episodes return NaN forces), sparing the loop a second reader of ``actuator_force``. With
    ``trajectory=True`` it takes neither stream but each episode's ``episode_trajectory``, the
    same floats in one message after the episode's end: the loop then has no third reader.
    """

    def __init__(self, node, spinner, namespace: str = '', collect: bool = True,
                 forces: bool = True, trajectory: bool = False):
        self.node = node
        self.spinner = spinner
        self.namespace = namespace.rstrip('/')
        prefix = self.namespace + '/'
        self._force_layout = topics.actuator_layout()
        self._state_layout = topics.state_layout()
        self._states = []
        self._episode_start = 0  # index in _states of the last state stamped 0
        self._forces = {}
        self._statuses = []
        self._finished_seen = {}  # episode name -> when its end report was first seen
        self._trajectories = {}  # episode name -> rows (qc_common.trajectory_msg)
        streams = ((topics.STATE, self._on_state), (topics.ACTUATOR_FORCE, self._on_force))[
            :(2 if forces else 1) if collect and not trajectory else 0]
        self._data_subs = [
            node.create_subscription(topics.JOINT_STATE_TYPE, prefix + topic, callback,
                                     STREAM_QOS, callback_group=spinner.hot_group, raw=True)
            for topic, callback in streams]
        self._forces_sub = self._data_subs[1] if len(self._data_subs) > 1 else None
        self._trajectory_sub = node.create_subscription(
            TRAJECTORY_TYPE, prefix + topics.EPISODE_TRAJECTORY, self._on_trajectory,
            TRAJECTORY_QOS) if trajectory else None
        self._status_sub = node.create_subscription(
            String, prefix + topics.EPISODE_STATUS, self._on_status, EPISODE_QOS)
        self._start_pub = node.create_publisher(String, prefix + topics.START_EPISODE,
                                                EPISODE_QOS)
        self._stop_pub = node.create_publisher(String, prefix + topics.STOP_EPISODE,
                                               EPISODE_QOS)
        self._settings_pub = node.create_publisher(String, prefix + topics.EPISODE_SETTINGS,
                                                   SETTINGS_QOS)
        self._params = {}  # node name -> its AsyncParameterClient, made when first used
        self._names = (f'{node.get_name()}_{i}' for i in itertools.count(1))

    def _parameters(self, node_name):
        """The parameter client of node ``node_name`` of the set (any node: a user's
        controller too)."""
        client = self._params.get(node_name)
        if client is None:
            client = self._params[node_name] = AsyncParameterClient(
                self.node, f'{self.namespace}/{node_name}')
        return client

    def _on_state(self, data):
        try:
            stamp = read_stamp_ns(data)
        except ValueError as exc:
            self._warn(f'dropped state: {exc}')
            return
        if stamp == 0:
            self._episode_start = len(self._states)
        self._states.append(data)

    def _on_force(self, data):
        fields, reason = decode_expected(self._force_layout, data, 'actuator_force')
        if fields is None:
            self._warn(f'dropped {reason}')
            return
        self._forces[fields[0]] = fields[3][0]

    def _on_trajectory(self, msg):
        try:
            episode, rows = read_trajectory(msg)
        except ValueError as exc:
            self._warn(f'dropped {exc}')
            return
        self._trajectories[episode] = rows

    def _on_status(self, msg):
        try:
            self._statuses.append(parse_status(msg.data))
        except ValueError as exc:
            self._warn(f'dropped {exc}')

    def _warn(self, text):
        self.node.get_logger().warning(text, throttle_duration_sec=1.0)

    def _spin_until(self, done, timeout_sec, what):
        if not self.spinner.spin_until(done, timeout_sec):
            raise SilError(f'{self.namespace or "/"}: {what} within {timeout_sec:g} s')

    def wait_until_connected(self, timeout_sec: float = 10.0, nodes=NODE_NAMES) -> None:
        """Wait until ``nodes`` (default all three) answer parameter requests and all topics
        are matched (a test playing one node leaves it out)."""
        def connected():
            return (all(self._parameters(name).services_are_ready() for name in nodes)
                    and all(sub.get_publisher_count() >= 1 for sub in self._data_subs
                            + [self._trajectory_sub] if sub is not None)
                    and self._status_sub.get_publisher_count() >= 1
                    and self._start_pub.get_subscription_count() >= 1
                    and self._stop_pub.get_subscription_count() >= 1)
        self._spin_until(connected, timeout_sec, f'{", ".join(nodes)} not all connected')
        for name in nodes:  # a service's reply path can match later than its requests
            self.get_parameters(name, ['use_sim_time'], timeout_sec)

    def _call(self, node_name, request, timeout_sec, attempts=5):
        """Call a parameter service, again if no reply came (requests here are idempotent)."""
        for _ in range(attempts):
            future = request(self._parameters(node_name))
            if self.spinner.spin_until(future.done, timeout_sec / attempts):
                return future.result()
            future.cancel()
        raise SilError(f'{self.namespace}/{node_name} did not answer within {timeout_sec:g} s')

    def set_parameters(self, node_name: str, values: dict, timeout_sec: float = 10.0) -> None:
        """Set parameters of one node of the set, all or none; SilError with the node's reason
        if refused."""
        params = [Parameter(name, value=value) for name, value in values.items()]
        self.check_set(node_name, values, self._call(
            node_name, lambda c: c.set_parameters_atomically(params), timeout_sec))

    def request_parameters(self, node_name: str, values: dict):
        """Ask one node of the set to take ``values`` (all or none) without waiting; returns the
        future, for ``check_set`` once it is done."""
        return self._parameters(node_name).set_parameters_atomically(
            [Parameter(name, value=value) for name, value in values.items()])

    def check_set(self, node_name: str, values: dict, response) -> None:
        """SilError with the node's reason if its answer to setting ``values`` is a refusal."""
        result = getattr(response, 'result', response)
        if not result.successful:
            error = SilError(f'{self.namespace}/{node_name} refused {values}: {result.reason}')
            error.reason = result.reason  # the node's own words
            raise error

    def get_parameters(self, node_name: str, names, timeout_sec: float = 10.0) -> dict:
        """Current values of ``names`` on one node of the set."""
        names = list(names)
        values = self._call(node_name, lambda c: c.get_parameters(names), timeout_sec).values
        return {name: Parameter.from_parameter_msg(ParameterMsg(name=name, value=value)).value
                for name, value in zip(names, values)}

    def parameter_kinds(self, node_name: str, names, timeout_sec: float = 10.0) -> dict:
        """``{name: (type, value)}`` of ``names`` on one node of the set, the type
        ``double``, ``double_array``, ``string``...; None for a parameter it does not have."""
        listed = set(self._call(node_name, lambda c: c.list_parameters(),
                                timeout_sec).result.names)
        kinds = dict.fromkeys(names)
        names = [name for name in names if name in listed]
        values = self._call(node_name, lambda c: c.get_parameters(names),
                            timeout_sec).values if names else []
        for name, value in zip(names, values):
            kind = Parameter.Type(value.type)
            kinds[name] = None if kind is Parameter.Type.NOT_SET else (
                kind.name.lower(), Parameter.from_parameter_msg(
                    ParameterMsg(name=name, value=value)).value)
        return kinds

    def node_settings(self, timeout_sec: float = 10.0, nodes=NODE_NAMES) -> dict:
        """Every parameter of ``nodes`` (road, plant and controller) now: ``{node: {name:
        value}}``."""
        settings = {}
        for node_name in nodes:
            listed = self._call(node_name, lambda c: c.list_parameters(), timeout_sec)
            settings[node_name] = self.get_parameters(node_name, sorted(listed.result.names),
                                                      timeout_sec)
        return settings

    def announce_settings(self, episode: str, settings: dict, **extra) -> None:
        """Publish how episode ``episode`` is set up (``node_settings()``, plus ``extra``) on
        ``episode_settings``, for recorders; call it before ``start_episode``."""
        self._settings_pub.publish(String(data=EpisodeSettings(
            episode, self.namespace or '/', settings, extra).to_json()))

    def run_episode(self, name: str = '', timeout_sec: float = 120.0) -> EpisodeResult:
        """Start an episode, wait for its end and every state of it; return what was received.

        Raises
        ------
        SilError
            If the plant does not report the episode's end within ``timeout_sec``.
        """
        return self.wait_for_episode(self.start_episode(name), timeout_sec)

    def start_episode(self, name: str = '') -> str:
        """Ask the plant to start an episode; return its name (for ``wait_for_episode``)."""
        name = name or next(self._names)
        refused = episode_name_error(name)
        if refused:
            raise SilError(f'cannot start {refused}')
        self._states.clear()
        self._episode_start = 0
        self._forces.clear()
        self._trajectories.clear()
        self._statuses.clear()
        self._finished_seen.clear()
        self._start_pub.publish(String(data=name))
        return name

    def stop_episode(self, name: str = '') -> None:
        """Ask the plant to end episode ``name`` (empty: whichever runs) as stopped."""
        self._stop_pub.publish(String(data=name))

    def episode_finished(self, name: str):
        """The plant's report on episode ``name`` if it has ended, else None (reports of that
        name that are not the plant's are ignored with a warning: ``end_reports``).

        Raises
        ------
        SilError
            If two reports with the episode's id disagree and its trajectory does not settle
            which one is the plant's.
        """
        rows = self._trajectories.get(name)
        report, ignored, conflict = plant_end_report(
            self._statuses, name, None if rows is None else len(rows))
        for stray in ignored:
            self._warn(f'ignored an end report of episode {name!r} ({stray.outcome.value}, '
                       f'episode_id {stray.episode_id!r}) that is not the plant\'s')
        if conflict:
            raise SilError(conflict)
        return report

    def wait_for_episode(self, name: str, timeout_sec: float = 120.0) -> EpisodeResult:
        """Wait for the end of episode ``name`` and every state of it; return the data."""
        self._spin_until(lambda: self.episode_finished(name) is not None, timeout_sec,
                         f'episode {name!r} did not finish')
        # state and status are different topics: the last states may still be in flight.
        self.spinner.spin_until(lambda: self._all_states_in(self.episode_finished(name)), 5.0)
        if self._trajectory_sub is not None:  # sent after the end and the last force
            self.spinner.spin_until(lambda: name in self._trajectories, 5.0)
        if self._forces_sub is not None:  # the controller answers the last state too, later
            stamps = [read_stamp_ns(d) for d in self._states[self._episode_start:][-5:]]
            self.spinner.spin_until(lambda: all(s in self._forces for s in stamps), 2.0)
        return self.poll_episode(name, states_grace_sec=0.0)

    def poll_episode(self, name: str, states_grace_sec: float = 5.0):
        """Episode ``name``'s data once it has ended and all its states are in, else None
        (without waiting: spin between calls).

        Raises
        ------
        SilError
            If states the plant published are still missing ``states_grace_sec`` after its end
            report (they were lost).
        """
        status = self.episode_finished(name)
        if status is None:
            return None
        if self._trajectory_sub is not None:
            return self._from_trajectory(name, status, states_grace_sec)
        states_in = self._all_states_in(status)
        if not states_in or not self._all_forces_in():
            seen = self._finished_seen.setdefault(name, time.monotonic())
            if time.monotonic() - seen < states_grace_sec:
                return None
            received = len(self._states) - self._episode_start
            if not states_in:
                raise SilError(f'episode {name!r}: received {received} of the {status.states} '
                               'states the plant published (was the client kept spinning?)')
            missing = sum(read_stamp_ns(d) not in self._forces
                          for d in self._states[self._episode_start:])
            raise SilError(f'episode {name!r}: no actuator force received for {missing} of its '
                           f'{received} states')
        stamps, positions, velocities = self._decode_states(self._states[self._episode_start:])
        return EpisodeResult(status, stamps * 1e-9, positions, velocities,
                             np.array([self._forces.get(int(s), np.nan) for s in stamps]))

    def _from_trajectory(self, name, status, grace_sec):
        rows = self._trajectories.get(name)
        if rows is None:
            seen = self._finished_seen.setdefault(name, time.monotonic())
            if time.monotonic() - seen < grace_sec:
                return None
            raise SilError(f'episode {name!r}: no episode_trajectory came after its end (was '
                           'the subscription matched when it started?)')
        # an episode cut short (preempted, diverged...) may lack its last force: its outcome
        # says what happened, and the caller decides
        unanswered = np.isnan(rows[:, 7]).any() and status.outcome is Outcome.DONE
        if len(rows) != status.states or unanswered:
            raise SilError(f'episode {name!r}: its trajectory holds {len(rows)} states, '
                           f'{int(np.isnan(rows[:, 7]).sum())} of them without a force; the '
                           f'plant published {status.states}')
        return EpisodeResult(status, rows[:, 0] * 1e-9, rows[:, 1:4], rows[:, 4:7],
                             rows[:, 7].copy())

    def _decode_states(self, messages):
        """Stamps [ns], positions and velocities (n, 3) of ``state`` messages: at once when all
        are the plant's own layout, else one by one (another frame_id, big-endian CDR)."""
        decoded = self._state_layout.decode_many(messages)
        if decoded is not None:
            stamps, arrays = decoded
            return stamps, arrays['position'], arrays['velocity']
        each = [decode_joint_state(d) for d in messages]
        return (np.array([m.stamp_ns for m in each], dtype=np.int64),
                np.array([m.position for m in each], dtype=float).reshape(-1, 3),
                np.array([m.velocity for m in each], dtype=float).reshape(-1, 3))

    def states_received(self) -> int:
        """How many ``state`` messages of the episode last started have come in so far."""
        return len(self._states) - self._episode_start

    def received_state_messages(self) -> list:
        """The ``state`` messages of the episode last started, as received (CDR bytes)."""
        return self._states[self._episode_start:]

    def _all_forces_in(self) -> bool:
        """True if every state of the episode has its force (or forces are not taken)."""
        if self._forces_sub is None:
            return True
        return all(read_stamp_ns(d) in self._forces for d in self._states[self._episode_start:])

    def _all_states_in(self, status) -> bool:
        published = status.states if self._data_subs else 0
        return len(self._states) - self._episode_start >= published

    def close(self) -> None:
        """Remove the client's subscriptions and publisher from the node (its parameter
        clients go with the node)."""
        for entity in self._data_subs + [self._status_sub, self._trajectory_sub]:
            if entity is not None:
                self.node.destroy_subscription(entity)
        self.node.destroy_publisher(self._start_pub)
        self.node.destroy_publisher(self._stop_pub)
        self.node.destroy_publisher(self._settings_pub)
