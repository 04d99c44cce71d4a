"""One batch of episodes spread over a pool's workers (``qc_tuner.workers``): each worker takes
the next job from the queue, has its parameters set, runs the episode and is scored; a failed
episode goes back to the front of the queue, and a worker that stops answering is dropped."""

import collections
from dataclasses import dataclass, field
import math
import time

from qc_client.sil_client import SilClient, SilError
from qc_common.episode import Outcome
from qc_tuner.objectives import divergence_contradicted, forces_not_from, received_metrics
from qc_tuner.worker_setup import other_starters

__all__ = ['Batch', 'MAX_FAILURES', 'RESEND_SEC', 'TunerError', 'WAKE_SEC', 'Worker', 'WorkersLost']

RESEND_SEC = 1.0
"""A parameter request unanswered this long is sent again (a request sent while the service
had no server, e.g. a controller being restarted, is lost; setting gains is idempotent)."""
WAKE_SEC = 0.05
"""Longest wait for news between looks at the workers' deadlines [s]."""
MAX_FAILURES = 3
"""Episodes in a row a worker may fail (input timeouts, lost states) before it is dropped."""


class TunerError(RuntimeError):
    """The tuning cannot go on (no worker left, bad settings); the message says why."""


class WorkersLost(TunerError):
    """Every worker set stopped answering: the tuning ends early (its checkpoint kept)."""

    def __init__(self, dropped):
        taken = dropped and all(BY_ANOTHER_CLIENT in why for why in dropped)
        super().__init__(('another client took every worker set (it started episodes or set '
                          "parameters there during this tuning's): " if taken else
                          'every worker set stopped answering: ') + '; '.join(dropped))


PREEMPTED_BY_OTHERS = 'preempted by another client starting episodes on the set'
"""Why an episode another client's ``start_episode`` ended runs again."""
BY_ANOTHER_CLIENT = 'each spoilt by another client on the set'
"""Why a worker is dropped whose failed episodes were all another client's doing."""


@dataclass
class Worker:
    """One node set and where its episode stands."""

    namespace: str
    client: SilClient
    job: object = None
    attempt: int = 0
    phase: str = 'idle'          # idle -> setting (gains) -> running (episode)
    futures: dict = None         # node name -> its answer to the job's parameters
    sent: float = 0.0            # when the parameter request went out
    deadline: float = 0.0
    failures: int = 0
    spoilt: int = 0              # of the failures in a row, those another client caused
    episodes: int = 0
    episode: str = ''            # the running episode's name on the wire
    log: list = field(default_factory=list)


class Batch:
    """``jobs`` (``qc_tuner.study.Job``) to score on ``pool``'s workers, each once."""

    def __init__(self, pool, jobs):
        self.pool = pool
        self.jobs = list(jobs)
        self.queue = collections.deque((job, 1) for job in self.jobs)
        self.costs = {}

    def run(self) -> list:
        """The objective's cost of each job on the road in use, in order."""
        pool = self.pool
        while len(self.costs) < len(self.jobs):
            for worker in list(pool.workers):
                # until it waits for news: a worker whose episode was just scored asks for its
                # next job now, not after the wait below (up to WAKE_SEC per episode, measured
                # at a third of an episode's time on a fast day)
                phase = None
                while worker.phase != phase and worker in pool.workers:
                    phase = worker.phase
                    self._advance(worker)
            if not pool.workers:
                raise WorkersLost(pool.dropped)
            # blocks until a status, trajectory or parameter answer comes in: polling here
            # (1 ms waits) woke this process a thousand times a second during each episode,
            # taking turns from the plant and controller on the same cores
            pool.spinner.spin_some(WAKE_SEC)
        return [self.costs[job.name] for job in self.jobs]

    def _advance(self, worker):
        pool = self.pool
        client, now = worker.client, time.monotonic()
        if worker.phase == 'idle' and self.queue:
            worker.job, worker.attempt = self.queue.popleft()
            self._request(worker, now)
            worker.phase, worker.deadline = 'setting', now + pool.answer_timeout
        elif worker.phase == 'setting':
            if all(future.done() for future in worker.futures.values()):
                if not self._taken(worker):
                    return
                worker.episode = f'{worker.job.name}~{pool.token}.{worker.attempt}'
                client.start_episode(worker.episode)
                worker.phase, worker.deadline = 'running', now + pool.episode_timeout
            elif now > worker.deadline:
                self._cancel(worker)
                self._requeue(worker)
                pool.drop(worker, f'its controller did not answer within '
                                  f'{pool.answer_timeout:g} s')
            elif now - worker.sent > RESEND_SEC:
                self._cancel(worker)
                pool.log(f'worker {worker.namespace or "/"}: {", ".join(worker.futures)} did not '
                         f'answer the parameter request within {RESEND_SEC:g} s; asking again')
                self._request(worker, now)
        elif worker.phase == 'running':
            try:
                result = client.poll_episode(worker.episode)
            except SilError as exc:  # states lost: run it again
                self._fail(worker, str(exc))
                return
            if result is not None:
                self._score(worker, result)
            elif now > worker.deadline:
                client.stop_episode(worker.episode)
                name = worker.job.name  # the requeue takes the job off the worker
                self._requeue(worker)
                pool.drop(worker, f'its plant did not end episode {name!r} within '
                                  f'{pool.episode_timeout:g} s')

    def _requests(self, job) -> dict:
        """``{node: {parameter: value}}`` that set ``job`` on a worker."""
        return job.parameters if job.parameters is not None else {
            self.pool.controller: {'gains': list(job.gains)}}

    def _request(self, worker, now):
        worker.futures = {node_name: worker.client.request_parameters(node_name, values)
                          for node_name, values in self._requests(worker.job).items()}
        worker.sent = now

    @staticmethod
    def _cancel(worker):
        for future in worker.futures.values():
            future.cancel()

    def _taken(self, worker) -> bool:
        """Whether every node took the job's parameters. A refused tune candidate costs +inf
        (each node's first refusal logged, with its reason; ``refusals`` counts them all);
        refused gains end the tuning (its bounds let them through)."""
        pool = self.pool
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
        pool.refusals[node_name] += 1
        if pool.refusals[node_name] == 1:
            pool.log(f'/{node_name} refused a candidate, which costs +inf: {reason} (its '
                     'further refusals are counted in the result, not logged)')
        self.costs[worker.job.name] = math.inf
        pool.assignments[worker.job.name] = worker.namespace or '/'
        worker.phase, worker.job = 'idle', None
        return False

    def _score(self, worker, result):
        pool = self.pool
        outcome = result.outcome
        doubt = _not_believed(pool.spec, worker.job, result)
        if doubt:
            self._fail(worker, f'episode {worker.job.name!r}: {doubt}', spoilt=True)
            return
        if outcome is Outcome.DONE and result.status.states == pool.spec.steps + 1:
            cost = pool.objective.cost(received_metrics(pool.spec, result), pool.passive)
        elif outcome is Outcome.DIVERGED:
            cost = math.inf
        elif outcome is Outcome.PREEMPTED:
            self._fail(worker, _preempted(pool, worker), spoilt=True)
            return
        else:
            self._fail(worker, f'episode {worker.job.name!r} ended {outcome.value} '
                               f'({result.status.reason or "no reason given"})')
            return
        self.costs[worker.job.name] = cost
        pool.assignments[worker.job.name] = worker.namespace or '/'
        worker.failures, worker.spoilt, worker.episodes = 0, 0, worker.episodes + 1
        worker.phase, worker.job = 'idle', None

    def _fail(self, worker, why, spoilt=False):
        """Run ``worker``'s episode again (``why`` it failed; ``spoilt``: another client's
        doing), dropping the worker after ``MAX_FAILURES`` in a row."""
        pool = self.pool
        pool.log(f'worker {worker.namespace or "/"}: {why}; the episode runs again')
        worker.failures += 1
        worker.spoilt = worker.spoilt + 1 if spoilt else 0
        self._requeue(worker)
        if worker.failures >= MAX_FAILURES:
            pool.drop(worker, f'{worker.failures} episodes in a row failed' + (
                f', {BY_ANOTHER_CLIENT}' if worker.spoilt == worker.failures else ''))

    def _requeue(self, worker):
        self.pool.reruns += 1
        self.queue.appendleft((worker.job, worker.attempt + 1))
        worker.phase, worker.job = 'idle', None


def _not_believed(spec, job, result) -> str:
    """'' or why an episode's data contradict what it reports (``objectives``): diverged
    within the limit, or forces not -K x of a gains candidate."""
    return divergence_contradicted(spec, result) or (
        forces_not_from(spec, result, job.gains) if job.parameters is None else '')


def _preempted(pool, worker) -> str:
    starters = other_starters(pool.node, worker.namespace)
    return (f'episode {worker.job.name!r} was {PREEMPTED_BY_OTHERS}'
            + (f' ({", ".join(starters)})' if starters else ''))
