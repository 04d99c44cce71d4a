"""What the tuner records: the best gains re-run on each road while ``record`` records them,
and the validation episodes in the worker plant's own bag."""

import contextlib
import os

from qc_common import topics
from qc_common.startup import BadInput
from qc_tuner.dispatch import TunerError
from qc_tuner.own_bags import RESULT_KEY, check_tuning_bags, clear_tuning_bag, recorder_log

__all__ = ['record_best', 'recording_validation']


@contextlib.contextmanager
def recording_validation(pool, options):
    """While in the block, the first worker's plant records its episodes to
    ``validation_bag`` (its ``record_bag``; with ``record_best`` over DDS only); yields the
    bag's path, or None when nothing is recorded."""
    if pool is None or not options.record_best:
        yield None
        return
    bag = options.validation_bag
    os.makedirs(os.path.dirname(os.path.abspath(bag)), exist_ok=True)
    client = pool.workers[0].client
    if options.resume and os.path.isdir(bag):  # the plant may write it still: closed first
        client.set_parameters('plant', {'record_bag': ''}, options.answer_timeout)
    if _replace_own(bag, options):
        pool.log(f'resumed: the validation bag {bag} of the run stopped is recorded again')
    client.set_parameters('plant', {'record_bag': bag}, options.answer_timeout)
    try:
        yield bag
    finally:
        client.set_parameters('plant', {'record_bag': ''}, options.answer_timeout)
    pool.log(f'validation episodes recorded to {bag}')


def _replace_own(bag, options) -> bool:
    """Remove ``bag`` if it is there and a resumed tuning's own (``qc_tuner.own_bags``,
    checked again: the check at start is minutes old); True if it was."""
    if not (options.resume and os.path.isdir(bag)):
        return False
    try:
        check_tuning_bags(options)
    except BadInput as exc:
        raise TunerError(str(exc)) from None
    return clear_tuning_bag(bag)


def record_best(spinner, pool, specs, passive, options, result, tuned, run=None) -> dict:
    """Re-run the best gains on each road on the first worker left while ``record`` records
    its topics; fills ``tuned`` ({road: metrics}); returns the result's ``best_episode``.
    ``run(name, spec, announce=...)``: how the best is run (default: ``pool.measure`` of
    ``result.best_gains``; ``result``: the ``TuningResult`` so far), returning its metrics."""
    from qc_bag.record import RECORDER_READY
    from qc_client.processes import start_node

    bag = options.best_episode_bag
    namespace = pool.workers[0].namespace
    os.makedirs(os.path.dirname(os.path.abspath(bag)), exist_ok=True)
    if _replace_own(bag, options):
        pool.log(f'resumed: the best episodes\' bag {bag} of the run stopped is recorded again')
    pool.log(f'recording the best {"gains" if run is None else "parameters"} re-run on '
             f'{namespace or "/"} to {bag}')
    names = topics.in_namespace(namespace, topics.EPISODE_TOPICS + (
        () if specs[0].realistic.ideal else topics.REALISTIC_TOPICS))
    # volatile: the bag holds the re-runs only, not the streams' history of the tuning episodes
    overrides = f'{bag}.qos_overrides.yaml'
    with open(overrides, 'w', encoding='utf-8') as f:
        f.writelines(f'{name}: {{durability: volatile}}\n' for name in names)
    recorder = start_node('qc_bag', 'record',
                          [*names, '-o', bag, '--qos-profile-overrides-path', overrides,
                           '--custom-data', f'{RESULT_KEY}={options.output}'],
                          recorder_log(bag), name='record')
    episodes = []
    try:
        if not recorder.wait_for_output(RECORDER_READY, options.connect_timeout,
                                        spinner.spin_some):
            raise TunerError(f'the recorder did not start; its output is in '
                             f'{recorder.log_path}')
        for spec in specs:
            road = spec.label
            name = f'tuned_best_{road}'

            def announce(client, name=name):
                client.announce_settings(name, client.node_settings(options.answer_timeout,
                                                                     pool.nodes),
                                         tuner_best_cost=result.best_cost,
                                         seed=result.seed)
            pool.use_road(spec, passive[road])
            tuned[road] = run(name, spec, announce=announce) if run is not None else pool.measure(
                name, result.best_gains, spec.state_convention, announce)
            episodes.append({'name': name, 'road': road, 'itse': tuned[road]['itse']})
    finally:
        recorder.stop()
    pool.log(f'best {"gains" if run is None else "parameters"} re-run on {namespace or "/"} on '
             f'{len(specs)} road(s), recorded to {bag}')
    return {'bag': bag, 'worker': namespace or '/', 'episodes': episodes,
            'itse': episodes[0]['itse'], 'outcome': 'done'}
