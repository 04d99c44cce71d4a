"""``ros2 run qc_bringup study``: the paper reproduced as published, the same study on the
physical car, and a ride comparison on an ISO 8608 road; writes ``docs/paper_study.md``.

Everything that the model allows runs through a road + plant + controller set over DDS and is
read back from its bags (``recordings/<run name>/paper`` and ``.../physical``):

1. As published (``docs/paper_errata.md``): the ``paper_as_published`` car with the plant's
   ``road_input: force`` (the paper's "roads" are force/reference inputs: a unit step, sin(t)
   for 0 <= t < pi, sin(t)), open loop and with K = lqr(diag(1, 22, 1, 7), 1e-6/122.1343), the
   step prescaled so the body settles at 1. 60 s episodes at dt = 0.01 s give the peaks, troughs
   and rise times. The settling times (thousands of seconds open loop: 10^6 lock-step steps) and
   the steady sinusoids come from the same model offline (scipy ``lsim``, frequency response);
   the study prints how far the node set's first 60 s are from that offline run.
2. The physical car (Table 1 in SI): the main job's three roads and ISO 8608 class C at 20 m/s,
   passive vs the paper's printed Gbest vs Abdussalam's K vs a PSO-tuned K (the tuner's offline
   backend, the paper's protocol) vs an LQR in deflection coordinates; the report's tables.

``--reduced`` runs a shorter version of everything (CI); the committed document is the full one.
"""

import argparse
import os
import shlex
import sys
import time

from qc_analysis.study_files import check_study_outputs
from qc_bag.record import RECORDER_READY
from qc_bringup.run_setup import RunSetupError, config_dir, prepare_run
from qc_bringup.scenarios import ROADS
from qc_client.processes import SetProcesses, start_node
from qc_common import interrupts, topics
from qc_common.startup import ArgumentParser, BadInput, entry_point, finite_option

# a node set per part: a bag of one part holds none of the other's transient-local history
NAMESPACES = {'paper': '/study_paper', 'physical': '/study_car'}
ISO_ROAD = {'profile': 'iso8608', 'iso_class': 'C', 'speed': 20.0, 'seed': 1,
            'start_time': 0.5}
LQR_DEFLECTION = {'state_convention': 'deflection', 'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4}
_NO_DESIGN = {'lqr_q_diag': [0.0] * 4, 'lqr_r': 0.0}


def _parse_args(argv):
    parser = ArgumentParser(prog='ros2 run qc_bringup study', description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--reduced', action='store_true',
                        help='shorter episodes, fewer runs, a small tuning (for CI)')
    parser.add_argument('--output', default='docs/paper_study.md',
                        help='the document to write; its figures go beside it in '
                             '<name without .md>/ (default docs/paper_study.md)')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace an --output document, or a figure folder beside it, that '
                             'an earlier study did not write (its own it replaces anyway)')
    parser.add_argument('--recordings', default='recordings', help='where the bags go')
    parser.add_argument('--run-name', default=None,
                        help='name of the recording (default study_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('--connect-timeout', default=30.0,
                        type=finite_option('--connect-timeout', 0.0, 3600.0, low_open=True))
    args = parser.parse_args(argv)
    try:  # the document is the study's own, remade each run; nothing else is replaced
        check_study_outputs(args.output, args.overwrite)
    except BadInput as exc:
        parser.error(str(exc))
    return args


class _Runner:
    """One node set and the recorder of one part."""

    def __init__(self, client, spinner, log_dir, timeout):
        self.client, self.spinner, self.log_dir, self.timeout = client, spinner, log_dir, timeout
        self.client.wait_until_connected(timeout)

    def record(self, bag, runs):
        """Run ``runs`` [(name, {node: parameters})] while ``record`` records into ``bag``."""
        recorder = start_node('qc_bag', 'record',
                              [*topics.in_namespace(self.client.namespace), '-o', bag],
                              os.path.join(self.log_dir, f'record_{os.path.basename(bag)}.log'),
                              name='record')
        try:
            if not recorder.wait_for_output(RECORDER_READY, self.timeout, self.spinner.spin_some):
                raise RuntimeError(f'the recorder did not start: see {recorder.log_path}')
            for name, parameters in runs:
                for node_name, values in parameters.items():
                    self.client.set_parameters(node_name, values)
                self.client.announce_settings(name, self.client.node_settings(), study=name)
                result = self.client.run_episode(name, timeout_sec=600.0)
                print(f'  {name}: {result.outcome.value}, {result.status.steps} steps in '
                      f'{result.status.wall_time:.1f} s', flush=True)
        finally:
            if recorder.stop() != 0:
                raise RuntimeError(f'the recorder failed: see {recorder.log_path}')


def paper_runs(study, duration):
    from qc_analysis import paper_study as ps
    plant = {'vehicle': 'paper_as_published', 'road_input': 'force', 'dt': 0.01,
             'duration': duration}
    return [(case.name, {
        'plant': {**plant, 'road_force_gain': case.force_gain(study)},
        'road': case.road_parameters(),
        'controller': {**_NO_DESIGN, 'state_convention': 'absolute',
                       'gains': [float(k) for k in case.gains(study)]}})
        for case in ps.CASES]


def _fixed(gains) -> dict:
    return {**_NO_DESIGN, 'state_convention': 'absolute', 'gains': [float(k) for k in gains]}


def physical_controllers(tuned_gains):
    from qc_analysis import paper_study as ps
    return {'passive': _fixed([0.0] * 4), 'paper_gbest': _fixed(ps.PRINTED_GBEST),
            'abdussalam': _fixed(ps.ABDUSSALAM_K), 'pso_tuned': _fixed(tuned_gains),
            'lqr_deflection': LQR_DEFLECTION}


def physical_runs(controllers, roads, duration, iso_duration):
    runs = []
    for road_name, road in roads.items():
        length = iso_duration if road['profile'] == 'iso8608' else duration
        for name, controller in controllers.items():
            runs.append((f'{road_name}_{name}', {
                'plant': {'vehicle': 'table1', 'road_input': 'displacement', 'dt': 0.001,
                          'duration': length, 'road_force_gain': 1.0},
                'road': road, 'controller': controller}))
    return runs


def tune_offline(reduced):
    """The paper's protocol on the physical car's pot-hole, by the tuner's offline backend."""
    from qc_tuner.episode_spec import EpisodeSpec
    from qc_tuner.offline import offline_itse
    from qc_tuner.samplers.pso import PsoSettings
    from qc_tuner.study import Study, TuningSettings

    spec = EpisodeSpec()
    size = {'population': 6, 'iterations': 3} if reduced else {}
    settings = TuningSettings(spec, PsoSettings(seed=1, **size))
    result = Study(settings, lambda jobs: offline_itse(spec, [j.gains for j in jobs]),
                    lambda _: None).run()
    return result


@entry_point('study', hold=True)
def main(argv=None):
    args = _parse_args(sys.argv[1:] if argv is None else argv)
    try:
        root, log_dir = prepare_run('study', args.recordings, args.run_name)
    except RunSetupError as exc:
        raise BadInput(str(exc)) from None
    started = time.monotonic()  # root: made, empty, by prepare_run
    # the study's numerics (scipy.signal, matplotlib), imported once its options passed: bad
    # options are refused without that second of start-up
    from qc_analysis import paper_study as ps
    interrupts.release()  # the offline tuning below takes a while: Ctrl-C must stop it
    study = ps.as_published()
    tuning = tune_offline(args.reduced)
    print(f'PSO (offline backend, {len(tuning["history"])} iterations): ITSE '
          f'{tuning["best_itse"]:.6g}, K = {[round(k, 1) for k in tuning["best_gains"]]}')

    import rclpy

    from qc_client.sil_client import SilClient, SilError
    from qc_common.spin import make_hot_group, spinner_for

    interrupts.hold()  # until the node processes are in the try that stops them
    sets = [SetProcesses(ns, plant={'autostart': False}, log_dir=log_dir, config_dir=config_dir())
            for ns in NAMESPACES.values()]
    node = spinner = None
    clients = []
    try:
        interrupts.release()
        rclpy.init(args=[])
        node = rclpy.create_node('study_runner')
        spinner = spinner_for(node, make_hot_group())
        clients = {part: SilClient(node, spinner, ns, collect=False)
                   for part, ns in NAMESPACES.items()}
        paper_bag, physical_bag = os.path.join(root, 'paper'), os.path.join(root, 'physical')
        print('1. the paper as published, through the node set:', flush=True)
        _Runner(clients['paper'], spinner, log_dir, args.connect_timeout).record(
            paper_bag, paper_runs(study, 30.0 if args.reduced else 60.0))
        roads = {name: case.parameters for name, case in ROADS.items()}
        roads['iso_c_20'] = ISO_ROAD
        if args.reduced:
            roads = {'pothole': roads['pothole'], 'iso_c_20': ISO_ROAD}
        controllers = physical_controllers(tuning['best_gains'])
        if args.reduced:
            controllers = {k: controllers[k] for k in ('passive', 'pso_tuned')}
        print('2. the physical car, through the node set:', flush=True)
        _Runner(clients['physical'], spinner, log_dir, args.connect_timeout).record(
            physical_bag, physical_runs(controllers, roads,
                                        2.0 if args.reduced else 5.0,
                                        3.0 if args.reduced else 20.0))
    except (SilError, RuntimeError) as exc:
        print(f'study: {exc}; node output is in {log_dir}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        for release in [c.close for c in dict(clients).values()] + [
                spinner and spinner.shutdown, node and node.destroy_node]:
            if release:
                release()
        rclpy.try_shutdown()
        for node_set in sets:
            node_set.stop()
    from qc_analysis.study_document import write_document

    write_document(args, study, tuning, paper_bag, physical_bag, log_dir,
                   shlex.join(['ros2', 'run', 'qc_bringup', 'study', *sys.argv[1:]]))
    print(f'wrote {args.output} in {time.monotonic() - started:.0f} s; bags in {root}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
