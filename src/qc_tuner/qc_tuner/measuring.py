"""One episode measured on a pool's first worker (``qc_tuner.workers``): the best design and the
baselines, for the record, with every metric and its outcome."""

import math

from qc_client.sil_client import SilClient, SilError
from qc_common.episode import Outcome
from qc_tuner.objectives import METRICS, divergence_contradicted, received_metrics

__all__ = ['Measurer']


class Measurer:
    """Measures episodes on the first worker left in ``pool`` (on a client that reads the
    forces: the worker's own if it does, else one made for it)."""

    def __init__(self, pool):
        self.pool = pool
        self._client = None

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
        # u = -K x, whatever law a candidate measured before left set
        client.set_parameters('controller', {'gains': [float(k) for k in gains],
                                             'state_convention': state_convention,
                                             'law': 'state_feedback'},
                              self.pool.answer_timeout)
        try:
            return self._run_measured(client, name, announce)
        finally:
            client.set_parameters('controller', {'state_convention':
                                                 self.pool.spec.state_convention},
                                  self.pool.answer_timeout)

    def measure_parameters(self, name: str, requests: dict, announce=None) -> dict:
        """``measure`` of a tune candidate: ``requests`` (``{node: {parameter: value}}``) set
        on the first worker left, then one episode ``name``."""
        client = self._measuring_client()
        for node_name, values in requests.items():
            client.set_parameters(node_name, values, self.pool.answer_timeout)
        return self._run_measured(client, name, announce)

    def _run_measured(self, client, name, announce) -> dict:
        """One episode ``name`` on ``client``'s set as it is set up, ``announce(client)`` just
        before its start; its metrics with ``outcome`` (+inf if it diverged)."""
        if announce is not None:
            announce(client)
        result = client.run_episode(name, self.pool.episode_timeout)
        doubt = divergence_contradicted(self.pool.spec, result)
        if doubt:
            raise SilError(f'episode {name!r}: {doubt}')
        if result.outcome is Outcome.DIVERGED:  # a design that is unstable on this car
            return {**{metric: math.inf for metric in METRICS}, 'outcome': 'diverged'}
        if result.outcome is not Outcome.DONE:
            raise SilError(f'episode {name!r} ended {result.outcome.value} '
                           f'({result.status.reason or "no reason given"})')
        return {**received_metrics(self.pool.spec, result), 'outcome': result.outcome.value}

    def _measuring_client(self) -> SilClient:
        worker = self.pool.workers[0]
        if self.pool.forces:
            return worker.client
        if self._client is None or self._client.namespace != worker.namespace.rstrip('/'):
            self._client = SilClient(self.pool.node, self.pool.spinner, worker.namespace)
            self._client.wait_until_connected(self.pool.answer_timeout * 4)
        return self._client
