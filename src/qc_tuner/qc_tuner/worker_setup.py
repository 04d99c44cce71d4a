"""How a worker set is set up for a tuning (``qc_tuner.workers``): the parameters of its
episode, and, with ``tune``, the tuned parameters' values, checked on every set."""

from qc_client.sil_client import SilError
from qc_common import topics
from qc_common.startup import BadInput
from qc_tuner.parameter_space import parameter_problem

__all__ = ['set_up_parameters', 'tuned_values']


def set_up_parameters(spec, controller: str, space) -> dict:
    """The parameters that set a worker up for ``spec``'s episode: a user's ``controller`` gets
    none, and what ``tune`` tunes is left as the set has it (so is ``lqr_r``, 0 for given
    gains, when the controller's LQR weights are tuned)."""
    wanted = spec.node_parameters()
    if controller != 'controller':
        del wanted['controller']
    for entry in space.entries if space is not None else ():
        values = wanted.get(entry.node, {})
        values.pop(entry.parameter, None)
        if entry.node == 'controller' and entry.parameter.startswith('lqr_'):
            values.pop('lqr_r', None)
        if entry.node == 'controller' and entry.parameter == 'ride_weights':
            values.pop('law', None)  # the law the user set them for
    return wanted


def tuned_values(pool, timeout_sec: float) -> dict:
    """The tuned parameters' values on the first worker (``{(node, parameter): value}``:
    the pool's ``start_values``), each checked on every worker of ``pool``: its node
    answers, it exists, it is a double or an entry of a double array. BadInput naming the
    first entry that cannot be tuned."""
    base = {}
    for worker in pool.workers:
        client, where = worker.client, worker.namespace or '/'
        for node_name in pool.space.nodes:
            try:
                client.wait_until_connected(timeout_sec, (node_name,))
            except SilError:
                raise BadInput(f'tune names node /{node_name}, which did not answer in '
                               f'worker set {where} within {timeout_sec:g} s (nodes there: '
                               f'{_node_names(pool.node, worker.namespace)})') from None
            entries = [e for e in pool.space.entries if e.node == node_name]
            kinds = client.parameter_kinds(node_name, {e.parameter for e in entries},
                                           pool.answer_timeout)
            for entry in entries:
                problem = parameter_problem(entry, kinds[entry.parameter])
                if problem:
                    raise BadInput(f'{problem} (worker set {where})')
                base.setdefault((node_name, entry.parameter), kinds[entry.parameter][1])
    return base


def _node_names(node, namespace) -> str:
    prefix = namespace.rstrip('/') or ''
    names = sorted(name for name, ns in node.get_node_names_and_namespaces()
                   if ns.rstrip('/') == prefix)
    return ', '.join(names) or 'none'


def other_starters(node, namespace: str) -> list:
    """The nodes other than ``node`` that publish on worker set ``namespace``'s
    ``start_episode`` (``/ns/name``): their starts preempt this tuning's episodes. A second
    node of ``node``'s own name (another tuner started the same way) counts as one: rclpy
    shows no publisher's id, so it is told apart by the node list."""
    topic = f'{namespace.rstrip("/")}/{topics.START_EPISODE}'
    me = (node.get_namespace().rstrip('/'), node.get_name())
    names = {(info.node_namespace.rstrip('/'), info.node_name)
             for info in node.get_publishers_info_by_topic(topic)}
    twins = sum((ns.rstrip('/'), name) == me for name, ns in node.get_node_names_and_namespaces())
    if twins < 2:
        names.discard(me)
    return sorted(f'{ns}/{name}' + (' (another of this name)' if (ns, name) == me else '')
                  for ns, name in names)


def warn_of_other_starters(pool) -> None:
    """Log, for each worker set, the other clients that start episodes on it: while one runs,
    this tuning's episodes are preempted (and named so when they are)."""
    for worker in pool.workers:
        starters = other_starters(pool.node, worker.namespace)
        if starters:
            pool.node.get_logger().warning(
                f'worker set {worker.namespace or "/"}: {", ".join(starters)} also publish '
                f'{topics.START_EPISODE}: their episodes preempt this tuning\'s (stop them, '
                'or give this tuning a set of its own)')
