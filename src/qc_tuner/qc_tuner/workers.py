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

The pool holds the workers and sets them up (``worker_setup``); a batch's episodes are spread
over them by ``dispatch.Batch``, and one episode is measured for the record by
``measuring.Measurer``.
"""

import collections
import time
import uuid

from qc_client.sil_client import SilClient, SilError
from qc_common.spin import single_threaded_blas
from qc_tuner.cars import CAR_PARAMETERS
from qc_tuner.dispatch import Batch, TunerError, Worker, WorkersLost
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.measuring import Measurer
from qc_tuner.objectives import Objective
from qc_tuner.worker_setup import set_up_parameters, tuned_values, warn_of_other_starters

__all__ = ['TunerError', 'WorkerPool', 'WorkersLost']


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
        self.node = node
        trajectory = score_from == 'trajectory'  # then no reader of the streams
        self.forces = self.objective.needs_forces or trajectory
        self.workers = [Worker(ns, SilClient(node, spinner, ns, forces=self.forces,
                                             trajectory=trajectory))
                        for ns in namespaces]
        self.measurer = Measurer(self)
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
        self.token = uuid.uuid4().hex[:8]

    # ---- set-up -----------------------------------------------------------------------------

    def connect(self, timeout_sec: float) -> dict:
        """Wait for every worker, read the tuned parameters' values (``start_values``, before
        anything is set: they are the user's) and set each worker up for the episode; drop
        those that do not answer.

        Returns the first connected worker's node settings (``SilClient.node_settings``).
        """
        deadline = time.monotonic() + timeout_sec
        self._each_worker(lambda client: client.wait_until_connected(
            max(1.0, deadline - time.monotonic()), self.nodes), timeout_sec)
        warn_of_other_starters(self)
        if self.space is not None:
            self.start_values = tuned_values(self, max(1.0, deadline - time.monotonic()))
        set_up = set_up_parameters(self.spec, self.controller, self.space)
        self._each_worker(lambda client: [client.set_parameters(node, values,
                                                                self.answer_timeout)
                                          for node, values in set_up.items()], timeout_sec)
        self.log(f'{len(self.workers)} worker set(s) ready: '
                 + ', '.join(w.namespace or '/' for w in self.workers))
        return self.workers[0].client.node_settings(self.answer_timeout, self.nodes)

    def _each_worker(self, call, timeout_sec) -> None:
        """``call(client)`` on each worker; one that fails is dropped; TunerError if none is
        left."""
        for worker in list(self.workers):
            try:
                call(worker.client)
            except SilError as exc:
                self.drop(worker, str(exc))
        if not self.workers:
            raise TunerError(f'no worker set answered within {timeout_sec:g} s: '
                             + '; '.join(self.dropped))

    # ---- evaluation -------------------------------------------------------------------------

    def use_road(self, spec: EpisodeSpec, passive=None) -> None:
        """Run the next episodes on ``spec``'s road and car (the same sample time), scored with
        ``passive``, the passive car's metrics there; a worker that does not take them is
        dropped. The plant's car is set only when it changes (a tuning of several ``cars``)."""
        wanted = spec.node_parameters()
        changes = {'road': wanted['road']}
        if (spec.vehicle, spec.realistic.actuator) != (self.spec.vehicle,
                                                        self.spec.realistic.actuator):
            changes['plant'] = {name: wanted['plant'][name] for name in CAR_PARAMETERS}
        for worker in list(self.workers):
            try:
                for node_name, values in changes.items():
                    worker.client.set_parameters(node_name, values, self.answer_timeout)
            except SilError as exc:
                self.drop(worker, str(exc))
        if not self.workers:
            raise WorkersLost(self.dropped)
        self.spec, self.passive = spec, passive

    def evaluate(self, jobs) -> list:
        """The objective's cost of each job (``qc_tuner.study.Job``) on the road in use, in
        order; every job scored once (``qc_tuner.dispatch.Batch``)."""
        return Batch(self, jobs).run()

    def measure(self, name: str, gains, state_convention: str, announce=None) -> dict:
        """One more episode with ``gains`` on ``state_convention`` (``Measurer.measure``)."""
        return self.measurer.measure(name, gains, state_convention, announce)

    def measure_parameters(self, name: str, requests: dict, announce=None) -> dict:
        """One more episode of a tune candidate (``Measurer.measure_parameters``)."""
        return self.measurer.measure_parameters(name, requests, announce)

    def drop(self, worker, why):
        """Take ``worker`` out of the pool, logging why."""
        # its client stays: the spinner's wait set holds its subscriptions until shutdown
        self.workers.remove(worker)
        self.dropped.append(f'{worker.namespace or "/"}: {why}')
        self.log(f'dropped worker {worker.namespace or "/"}: {why}')

    def close(self):
        for worker in self.workers:
            worker.client.close()
