"""The middleware backend: tuning episodes run on node sets (``workers``) over DDS, at once.

Each worker is a road + plant + controller set in its own namespace, on this host or another of
the same ROS domain. For each episode the pool sets the controller's ``gains`` through its
parameter service (with ``tune``: the tuned parameters of each tuned node, one request per
node, any node, a user's controller too; a refusal costs the candidate +inf), starts the
episode on ``start_episode``, takes the plant's ``episode_trajectory`` after its end (every
state and the force taken for it; or, with ``score_from`` state, every ``state`` and
``actuator_force`` as they pass) and scores the objective from them
(``objectives.episode_metrics``). An episode is scored only if it ended ``done`` with every
state and force received (``diverged`` scores +inf); any other end (an input timeout, a lost
state, a preemption) puts it back in the queue. A worker that does not answer (its parameter
service or its plant) is dropped, and its episode goes to another.
"""

import collections
from dataclasses import dataclass, field
import math
import time
import uuid

from qc_client.sil_client import SilClient, SilError
from qc_common.episode import Outcome
from qc_common.spin import single_threaded_blas
from qc_common.startup import BadInput
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import METRICS, Objective, episode_metrics
from qc_tuner.parameter_space import parameter_problem

__all__ = ['TunerError', 'WorkerPool', 'received_metrics']

RESEND_SEC = 1.0
"""A parameter request unanswered this long is sent again (a request sent while the service
had no server, e.g. a controller being restarted, is lost; setting gains is idempotent)."""
WAKE_SEC = 0.05
"""Longest wait for news between looks at the workers' deadlines [s]."""
MAX_FAILURES = 3
"""Episodes in a row a worker may fail (input timeouts, lost states) before it is dropped."""


def received_metrics(spec: EpisodeSpec, result) -> dict:
    """``objectives.episode_metrics`` of an episode as received (``SilClient`` EpisodeResult)."""
    return episode_metrics(spec.vehicle, spec.itse_signal, result.time, result.positions,
                           result.velocities, result.force, spec.realistic.actuator)


class TunerError(RuntimeError):
    """The tuning cannot go on (no worker left, bad settings); the message says why."""


@dataclass
class _Worker:
    namespace: str
    client: SilClient
    job: object = None
    attempt: int = 0
    phase: str = 'idle'          # idle -> setting (gains) -> running (episode)
    futures: dict = None         # node name -> its answer to the job's parameters
    sent: float = 0.0            # when the parameter request went out
    deadline: float = 0.0
    failures: int = 0
    episodes: int = 0
    episode: str = ''            # the running episode's name on the wire
    log: list = field(default_factory=list)


class WorkerPool:
    """Runs batches of tuning episodes on the node sets in ``namespaces``.

    Parameters
    ----------
    node, spinner
        The tuner's node and its LockstepSpinner (the pool spins it while it waits).
    namespaces : list of str
        One namespace per worker set (``''`` or ``/`` for a set without one).
    spec : EpisodeSpec
        The episode every worker is set up to run.
    log : callable
        Where warnings (dropped workers, re-run episodes) go.
    answer_timeout : float
        Wall time a worker has to answer a parameter request [s].
    episode_timeout : float
        Wall time an episode may take from its start request to its end report [s].
    objective : Objective
        The cost (default: ITSE).
    score_from : str
        ``trajectory``: each episode scored from the plant's ``episode_trajectory``;
        ``state``: from the ``state`` (and ``actuator_force``) streams as they pass.
    controller : str
        The node of each set that answers ``state``: ``controller`` (qc_controller, which the
        pool sets up for the episode), or a user's, which is set only through ``space``.
    space : ParameterSpace
        With ``tune``: what is tuned (its nodes must answer; its parameters are left alone
        when a set is set up).
    """

    def __init__(self, node, spinner, namespaces, spec: EpisodeSpec, log=print,
                 answer_timeout: float = 5.0, episode_timeout: float = 60.0,
                 objective: Objective = None, score_from: str = 'trajectory',
                 controller: str = 'controller', space=None):
        if not namespaces:
            raise TunerError('workers is empty: name at least one node set namespace')
        if len(set(namespaces)) != len(namespaces):
            raise TunerError(f'workers = {list(namespaces)} names a set twice')
        self.spinner = spinner
        # this process shares the cores with the lock-step nodes: an OpenBLAS worker left
        # spinning after a cost is computed would slow the next episode (see qc_common.spin)
        single_threaded_blas()
        self.spec = spec
        self.objective = objective or Objective()
        self.passive = None  # the passive car's metrics on the road in use (objective ride)
        self.log = log
        self.answer_timeout = answer_timeout
        self.episode_timeout = episode_timeout
        # a second reader of actuator_force slows the loop: take the forces only if the cost
        # reads them (``measure`` takes them in any case, on a client of its own)
        self._node = node
        self._trajectory = score_from == 'trajectory'  # then no reader of the streams
        self._forces = self.objective.needs_forces or self._trajectory
        self._measurer = None
        self.workers = [_Worker(ns, SilClient(node, spinner, ns, forces=self._forces,
                                              trajectory=self._trajectory))
                        for ns in namespaces]
        self.controller, self.space = controller, space
        self.start_values = {}  # with ``space``: its parameters' values once connected
        self.nodes = ('road', 'plant', controller)  # answer before a set counts as connected
        self.refusals = collections.Counter()  # node -> tune candidates it refused
        self.dropped = []
        self.reruns = 0
        self.assignments = {}  # episode name -> namespace that scored it
        # Episode names on the wire carry this tuner's token and the attempt: the plant's
        # transient-local status history (of an earlier, killed tuner, or an earlier attempt)
        # then never passes for this attempt's report.
        self._token = uuid.uuid4().hex[:8]

    # ---- set-up -----------------------------------------------------------------------------

    def connect(self, timeout_sec: float) -> dict:
        """Wait for every worker and set it up for the episode; drop those that do not answer.

        Returns the first connected worker's node settings (``SilClient.node_settings``).
        """
        deadline = time.monotonic() + timeout_sec
        for worker in list(self.workers):
            try:
                worker.client.wait_until_connected(max(1.0, deadline - time.monotonic()),
                                                   self.nodes)
                for node_name, values in self._set_up().items():
                    worker.client.set_parameters(node_name, values, self.answer_timeout)
            except SilError as exc:
                self._drop(worker, str(exc))
        if not self.workers:
            raise TunerError(f'no worker set answered within {timeout_sec} s: '
                             + '; '.join(self.dropped))
        if self.space is not None:
            self.start_values = self._tuned_values(max(1.0, deadline - time.monotonic()))
        self.log(f'{len(self.workers)} worker set(s) ready: '
                 + ', '.join(w.namespace or '/' for w in self.workers))
        return self.workers[0].client.node_settings(self.answer_timeout, self.nodes)

    def _set_up(self) -> dict:
        """The parameters that set a worker up for the episode: a user's controller gets
        none, and what ``tune`` tunes is left as the set has it (so is ``lqr_r``, 0 for given
        gains, when the controller's LQR weights are tuned)."""
        wanted = self.spec.node_parameters()
        if self.controller != 'controller':
            del wanted['controller']
        for entry in self.space.entries if self.space is not None else ():
            values = wanted.get(entry.node, {})
            values.pop(entry.parameter, None)
            if entry.node == 'controller' and entry.parameter.startswith('lqr_'):
                values.pop('lqr_r', None)
        return wanted

    def _tuned_values(self, timeout_sec: float) -> dict:
        """The tuned parameters' values on the first worker (``{(node, parameter): value}``:
        the pool's ``start_values``), each checked on every worker: its node answers, it
        exists, it is a double or an entry of a double array. BadInput naming the first entry
        that cannot be tuned."""
        base = {}
        for worker in self.workers:
            client, where = worker.client, worker.namespace or '/'
            for node_name in self.space.nodes:
                try:
                    client.wait_until_connected(timeout_sec, (node_name,))
                except SilError:
                    raise BadInput(f'tune names node /{node_name}, which did not answer in '
                                   f'worker set {where} within {timeout_sec} s (nodes there: '
                                   f'{self._node_names(worker.namespace)})') from None
                entries = [e for e in self.space.entries if e.node == node_name]
                kinds = client.parameter_kinds(node_name, {e.parameter for e in entries},
                                               self.answer_timeout)
                for entry in entries:
                    problem = parameter_problem(entry, kinds[entry.parameter])
                    if problem:
                        raise BadInput(f'{problem} (worker set {where})')
                    base.setdefault((node_name, entry.parameter), kinds[entry.parameter][1])
        return base

    def _node_names(self, namespace) -> str:
        prefix = namespace.rstrip('/') or ''
        names = sorted(name for name, ns in self._node.get_node_names_and_namespaces()
                       if ns.rstrip('/') == prefix)
        return ', '.join(names) or 'none'

    # ---- evaluation -------------------------------------------------------------------------

    def use_road(self, spec: EpisodeSpec, passive=None) -> None:
        """Run the next episodes on ``spec``'s road (the same car and sample time), scored with
        ``passive``, the passive car's metrics on that road; a worker that does not take the
        road is dropped."""
        for worker in list(self.workers):
            try:
                worker.client.set_parameters('road', spec.node_parameters()['road'],
                                             self.answer_timeout)
            except SilError as exc:
                self._drop(worker, str(exc))
        if not self.workers:
            raise TunerError('every worker set stopped answering: ' + '; '.join(self.dropped))
        self.spec, self.passive = spec, passive

    def evaluate(self, jobs) -> list:
        """The objective's cost of each job (``qc_tuner.study.Job``) on the road in use, in
        order; every job scored once."""
        queue = collections.deque((job, 1) for job in jobs)
        costs = {}
        while len(costs) < len(jobs):
            for worker in list(self.workers):
                # until it waits for news: a worker whose episode was just scored asks for its
                # next job now, not after the wait below (up to WAKE_SEC per episode, measured
                # at a third of an episode's time on a fast day)
                phase = None
                while worker.phase != phase and worker in self.workers:
                    phase = worker.phase
                    self._advance(worker, queue, costs)
            if not self.workers:
                raise TunerError('every worker set stopped answering: ' + '; '.join(self.dropped))
            # blocks until a status, trajectory or parameter answer comes in: polling here
            # (1 ms waits) woke this process a thousand times a second during each episode,
            # taking turns from the plant and controller on the same cores
            self.spinner.spin_some(WAKE_SEC)
        return [costs[job.name] for job in jobs]

    def _advance(self, worker, queue, costs):
        client, now = worker.client, time.monotonic()
        if worker.phase == 'idle' and queue:
            worker.job, worker.attempt = queue.popleft()
            self._request(worker, now)
            worker.phase, worker.deadline = 'setting', now + self.answer_timeout
        elif worker.phase == 'setting':
            if all(future.done() for future in worker.futures.values()):
                if not self._taken(worker, costs):
                    return
                worker.episode = f'{worker.job.name}~{self._token}.{worker.attempt}'
                client.start_episode(worker.episode)
                worker.phase, worker.deadline = 'running', now + self.episode_timeout
            elif now > worker.deadline:
                self._cancel(worker)
                self._requeue(worker, queue)
                self._drop(worker, f'its controller did not answer within '
                                   f'{self.answer_timeout} s')
            elif now - worker.sent > RESEND_SEC:
                self._cancel(worker)
                self.log(f'worker {worker.namespace or "/"}: {", ".join(worker.futures)} did not '
                         f'answer the parameter request within {RESEND_SEC} s; asking again')
                self._request(worker, now)
        elif worker.phase == 'running':
            try:
                result = client.poll_episode(worker.episode)
            except SilError as exc:  # states lost: run it again
                self._fail(worker, queue, str(exc))
                return
            if result is not None:
                self._score(worker, queue, costs, result)
            elif now > worker.deadline:
                client.stop_episode(worker.episode)
                name = worker.job.name  # the requeue takes the job off the worker
                self._requeue(worker, queue)
                self._drop(worker, f'its plant did not end episode {name!r} within '
                                   f'{self.episode_timeout} s')

    def _requests(self, job) -> dict:
        """``{node: {parameter: value}}`` that set ``job`` on a worker."""
        return job.parameters if job.parameters is not None else {
            self.controller: {'gains': list(job.gains)}}

    def _request(self, worker, now):
        worker.futures = {node_name: worker.client.request_parameters(node_name, values)
                          for node_name, values in self._requests(worker.job).items()}
        worker.sent = now

    @staticmethod
    def _cancel(worker):
        for future in worker.futures.values():
            future.cancel()

    def _taken(self, worker, costs) -> bool:
        """Whether every node took the job's parameters. A refused tune candidate costs +inf
        (each node's first refusal logged, with its reason; ``refusals`` counts them all);
        refused gains end the tuning (its bounds let them through)."""
        requests = self._requests(worker.job)
        refusal = None
        for node_name, future in worker.futures.items():
            try:
                worker.client.check_set(node_name, requests[node_name], future.result())
            except SilError as exc:
                if worker.job.parameters is None:
                    raise TunerError(str(exc)) from None
                refusal = (node_name, exc.reason)
                break
        if refusal is None:
            return True
        node_name, reason = refusal
        self.refusals[node_name] += 1
        if self.refusals[node_name] == 1:
            self.log(f'/{node_name} refused a candidate, which costs +inf: {reason} (its '
                     'further refusals are counted in the result, not logged)')
        costs[worker.job.name] = math.inf
        self.assignments[worker.job.name] = worker.namespace or '/'
        worker.phase, worker.job = 'idle', None
        return False

    def _score(self, worker, queue, costs, result):
        outcome = result.outcome
        if outcome is Outcome.DONE and result.status.states == self.spec.steps + 1:
            cost = self.objective.cost(received_metrics(self.spec, result), self.passive)
        elif outcome is Outcome.DIVERGED:
            cost = math.inf
        else:
            self._fail(worker, queue, f'episode {worker.job.name!r} ended {outcome.value} '
                                      f'({result.status.reason or "no reason given"})')
            return
        costs[worker.job.name] = cost
        self.assignments[worker.job.name] = worker.namespace or '/'
        worker.failures, worker.episodes = 0, worker.episodes + 1
        worker.phase, worker.job = 'idle', None

    def _fail(self, worker, queue, why):
        self.log(f'worker {worker.namespace or "/"}: {why}; the episode runs again')
        worker.failures += 1
        self._requeue(worker, queue)
        if worker.failures >= MAX_FAILURES:
            self._drop(worker, f'{worker.failures} episodes in a row failed')

    def _requeue(self, worker, queue):
        self.reruns += 1
        queue.appendleft((worker.job, worker.attempt + 1))
        worker.phase, worker.job = 'idle', None

    def _drop(self, worker, why):
        # its client stays: the spinner's wait set holds its subscriptions until shutdown
        self.workers.remove(worker)
        self.dropped.append(f'{worker.namespace or "/"}: {why}')
        self.log(f'dropped worker {worker.namespace or "/"}: {why}')

    def measure(self, name: str, gains, state_convention: str, announce=None) -> dict:
        """Run one more episode ``name`` on the road in use with ``gains`` on
        ``state_convention``, on the first worker left (the best gains, and the baselines, for
        the record); ``announce(client)`` is called just before its start. Returns its
        metrics (``received_metrics``), with ``outcome``; the worker's convention is put back.

        Raises
        ------
        SilError
            If the worker does not answer, or the episode ends neither ``done`` nor
            ``diverged`` (whose metrics are +inf).
        """
        client = self._measuring_client()
        client.set_parameters('controller', {'gains': [float(k) for k in gains],
                                             'state_convention': state_convention},
                              self.answer_timeout)
        try:
            return self._run_measured(client, name, announce)
        finally:
            client.set_parameters('controller', {'state_convention':
                                                 self.spec.state_convention},
                                  self.answer_timeout)

    def measure_parameters(self, name: str, requests: dict, announce=None) -> dict:
        """``measure`` of a tune candidate: ``requests`` (``{node: {parameter: value}}``) set
        on the first worker left, then one episode ``name``."""
        client = self._measuring_client()
        for node_name, values in requests.items():
            client.set_parameters(node_name, values, self.answer_timeout)
        return self._run_measured(client, name, announce)

    def _run_measured(self, client, name, announce) -> dict:
        """One episode ``name`` on ``client``'s set as it is set up, ``announce(client)`` just
        before its start; its metrics with ``outcome`` (+inf if it diverged)."""
        if announce is not None:
            announce(client)
        result = client.run_episode(name, self.episode_timeout)
        if result.outcome is Outcome.DIVERGED:  # a design that is unstable on this car
            return {**{metric: math.inf for metric in METRICS}, 'outcome': 'diverged'}
        if result.outcome is not Outcome.DONE:
            raise SilError(f'episode {name!r} ended {result.outcome.value} '
                           f'({result.status.reason or "no reason given"})')
        return {**received_metrics(self.spec, result), 'outcome': result.outcome.value}

    def _measuring_client(self) -> SilClient:
        worker = self.workers[0]
        if self._forces:
            return worker.client
        if self._measurer is None or self._measurer.namespace != worker.namespace.rstrip('/'):
            self._measurer = SilClient(self._node, self.spinner, worker.namespace)
            self._measurer.wait_until_connected(self.answer_timeout * 4)
        return self._measurer

    def close(self):
        for worker in self.workers:
            worker.client.close()
