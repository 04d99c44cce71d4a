"""``ros2 run qc_bringup sil``: the main job.

Starts road, plant and controller as three ``ros2 run`` processes talking over DDS; tunes the
gains on them with ``ros2 run qc_tuner tuner`` (``--tune short``, the default: LQR weights on
the deflection state, seeded with the plain LQR, ITSE under the largest peak force the plain LQR
designs use, about a minute; ``--tune paper``: the paper's box and 20 particles x 50
iterations); then, recording, runs the paper's three roads (pothole, speed bump, rough) with
each controller (open loop, LQR on the absolute state, LQR on the deflection state, and the
tuned gains; or, with ``--controllers external:NODE``, a controller of the user's own that the
user started in the set's namespace: qc_controller is then not started); then writes the report
of the recording and prints its tables and the paths of its plots. The plant writes the bag
itself (its ``record_bag`` parameter) unless ``--recorder external`` asks for ``ros2 run qc_bag
record``. Roads and gains are switched between episodes through the nodes' parameter services,
exactly as a user or the tuner would, and every node's parameters are published on
``episode_settings`` before each episode, so the bag (``recordings/<run name>/``) alone says how
each episode was made.
"""

import argparse
from dataclasses import replace
import math
import os
import shlex
import shutil
import signal
import sys
import time

from qc_bag.record import RECORDER_READY
from qc_bringup.run_setup import RunSetupError, config_dir, prepare_run, release_run
from qc_bringup.scenarios import CONTROLLERS, ROADS, TUNED, tuned_controller
from qc_client.processes import SetProcesses, ros_args, start_node
from qc_common import interrupts, topics
from qc_common.startup import ArgumentParser, BadInput, entry_point, finite_option, int_option
from qc_common.written import written
from qc_model.ranges import DT_RANGE, PLANT_DT

__all__ = ['main']

RIDE_CAR = {'force_limit': 2000.0, 'actuator_time_constant': 0.01, 'tire_lift_off': True}
"""The car ``--tune ride`` tunes and measures on: an actuator of a car's corner (2 kN, 10 ms
lag), and a tyre that cannot pull."""
TUNING = {
    # beats passive and both plain LQRs on ITSE with no more force than they use (the limit
    # is set from them), in about a minute over DDS here: docs/tuning.md
    'short': {'population': 12, 'iterations': 15, 'search_space': 'lqr_weights',
              'state_convention': 'deflection', 'seed_designs': ['lqr']},
    # the paper's Table 2 box and protocol, exactly
    'paper': {'population': 20, 'iterations': 50},
    # comfort (Wk RMS over passive) on three roads within 0.15 m of travel (the passive car's
    # peak on the 0.1 m pot-hole is 0.13 m) on a real actuator (2 kN, 10 ms lag) and a wheel
    # that can leave the road; gains in a box that scales with the car, seeded with the fitted
    # skyhook and comfort LQR; searched offline (the plant's own numerics), the best confirmed
    # over DDS, judged on roads it never saw; and the trade-off with road holding: three more
    # weightings, the non-dominated ones kept and drawn
    # (CMA-ES, started at the fitted skyhook: at the same 784 episodes it comes within 1 % of
    # the best on 9 of 10 seeds of bench/samplers.py, PSO on none, and beats PSO 16 x 4 with 45
    # refining iterations, the previous pipeline, by 3.8 % on the median; docs/tuning.md)
    # the command within what the actuator gives (unlimited, CMA-ES finds gains that command
    # 25 times the 2 kN and ride the saturation)
    'ride': {'sampler': 'cmaes', 'population': 16, 'iterations': 49, 'objective': 'ride',
             'travel_limit': 0.15, 'force_limit': RIDE_CAR['force_limit'],
             'roads': ['pothole', 'bump', 'iso8608'],
             'search_space': 'gains', 'state_convention': 'deflection',
             'seed_designs': ['skyhook', 'comfort_lqr', 'lqr'], 'offline_first': True,
             'pareto_points': 3, **{f'plant.{name}': value for name, value in RIDE_CAR.items()}},
    # the same car, roads and limits with 0.2 s of the road ahead shown to the controller: the
    # preview LQ's ride_weights (law preview_lq) by CMA-ES started at the fitted preview LQ,
    # searched offline, the best confirmed over DDS, judged against every baseline (the
    # preview LQ without look-ahead among them) on roads it never saw: docs/controllers.md
    'preview': {'sampler': 'cmaes', 'population': 8, 'iterations': 12, 'objective': 'ride',
                'travel_limit': 0.15, 'force_limit': RIDE_CAR['force_limit'],
                'roads': ['pothole', 'bump', 'iso8608'], 'search_space': 'ride_weights',
                'state_convention': 'deflection',
                'seed_designs': ['preview_lq', 'discrete_comfort_lqr'], 'offline_first': True,
                'plant.lookahead_time': 0.2,
                **{f'plant.{name}': value for name, value in RIDE_CAR.items()}},
}
SEMI_ACTIVE_CAR = {'actuator': 'semi_active', 'damping_range': [300.0, 4000.0],
                   'actuator_time_constant': 0.01, 'tire_lift_off': True}
"""The car ``--tune semi_active`` tunes and measures on: a car's continuously controlled damper
(300-4000 N s/m, a 10 ms valve) in place of b1, and a tyre that cannot pull."""
TUNING['semi_active'] = {
    # the ride objective of --tune ride on the semi-active car: the gains are the force wanted
    # of the damper, in a box of a damper's scale (2.5 c_max on the rates, about k1 on the
    # travel and 0.2 k2 on the tyre; CMA-ES's first step is a tenth of it), by CMA-ES
    # started at the best fitted semi-active design, searched offline, the best confirmed over
    # DDS, judged on roads it never saw against passive and every semi-active baseline; and
    # which suspension: the same car passive, with the best fixed damping, semi-active, and
    # active with and without look-ahead (docs/suspensions.md)
    'sampler': 'cmaes', 'population': 16, 'iterations': 30, 'objective': 'ride',
    'travel_limit': 0.15, 'roads': ['pothole', 'bump', 'iso8608'], 'search_space': 'gains',
    'state_convention': 'deflection',
    'seed_designs': ['skyhook_passive', 'hybrid', 'comfort_lqr', 'fixed_damping'],
    'lower_bounds': [-20000.0, -10000.0, -40000.0, -10000.0],
    'upper_bounds': [20000.0, 10000.0, 40000.0, 10000.0], 'offline_first': True,
    **{f'plant.{name}': value for name, value in SEMI_ACTIVE_CAR.items()}}
TUNING_TEXT = {
    'ride': 'ISO 2631-1 Wk RMS over passive within 0.15 m of travel on an actuator of 2 kN with '
            'a 10 ms lag and a wheel that can lift off, validated on roads it never saw, with a '
            'Pareto front',
    'preview': 'ISO 2631-1 Wk RMS over passive within 0.15 m of travel on an actuator of 2 kN '
               'with a 10 ms lag, 0.2 s of look-ahead and a wheel that can lift off, validated '
               'on roads it never saw',
    'semi_active': 'ISO 2631-1 Wk RMS over passive within 0.15 m of travel on a semi-active '
                   'damper of [300, 4000] N s/m with a 10 ms valve and a wheel that can lift '
                   'off, validated on roads it never saw',
}
"""What each ride tuning is, in words (the others are ITSE of z1 - zr)."""
FORCE_LIMITED = ('short',)
"""Tunings whose force limit is the largest peak force of the plain LQR designs."""



def _parse_args(argv):
    parser = ArgumentParser(
        prog='ros2 run qc_bringup sil', description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--roads', default=','.join(ROADS),
                        help=f'comma-separated roads (default: all of {", ".join(ROADS)})')
    parser.add_argument('--controllers', default=None,
                        help='comma-separated controllers (default: all of '
                             f'{", ".join(CONTROLLERS)}, and {TUNED} unless --tune none), or '
                             f'{EXTERNAL}NODE alone: your controller node, started by you in '
                             'the namespace (qc_controller is then not started)')
    parser.add_argument('--tune', default='short', choices=[*TUNING, 'none'],
                        help='tuning step first: short (ITSE under the plain LQR\'s peak force, '
                             "12 x 15, default), paper (the paper's box and 20 x 50), ride "
                             '(ISO 2631-1 comfort on pothole, bump and ISO 8608 class C within '
                             '0.15 m of travel, with a Pareto front), preview (the same with '
                             "0.2 s of the road ahead: the preview LQ's weights), semi_active "
                             '(the same on a semi-active damper, with which suspension) or '
                             'none')
    parser.add_argument('--tune-population', type=int_option('--tune-population', 1, 100000),
                        default=None,
                        help="particles (default: the --tune choice's)")
    parser.add_argument('--tune-iterations', type=int_option('--tune-iterations', 1, 100000),
                        default=None,
                        help="iterations (default: the --tune choice's)")
    parser.add_argument('--tune-seed', type=int_option('--tune-seed', 0, 2 ** 31 - 1), default=1,
                        help='seed of the tuning')
    parser.add_argument('--duration', type=finite_option('--duration', 0.0, 1e6, low_open=True),
                        default=5.0, help='episode length [s]')
    parser.add_argument('--dt', type=finite_option('--dt', *DT_RANGE), default=PLANT_DT,
                        help='sample time [s]')
    parser.add_argument('--namespace', default='/sil', help='namespace of the node set')
    parser.add_argument('--log-dir', default=None, help="where the nodes' output goes")
    parser.add_argument('--connect-timeout', default=30.0,
                        type=finite_option('--connect-timeout', 0.0, 3600.0, low_open=True),
                        help='how long to wait for the nodes to connect [s]')
    parser.add_argument('--run-name', default=None,
                        help='name of the recording (default sil_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('--recordings', default='recordings',
                        help='directory the recording goes into (default: recordings)')
    parser.add_argument('--live', action='store_true',
                        help='serve the node set live over the Foxglove WebSocket protocol '
                             '(ros2 run qc_live live) and print its URL')
    parser.add_argument('--live-port', type=int_option('--live-port', 0, 65535), default=None,
                        help='port of the live view (default 8765; 0: a free one)')
    parser.add_argument('--recorder', default='plant', choices=['plant', 'external'],
                        help="who writes the bag: the plant itself (its record_bag parameter, "
                             "default; it costs the loop next to nothing) or a separate "
                             "'ros2 run qc_bag record' (one more reader of every stream)")
    args = parser.parse_args(argv)
    if args.run_name is not None and (not args.run_name or '/' in args.run_name
                                      or args.run_name in ('.', '..')):
        parser.error(f'--run-name {args.run_name!r} must be a plain directory name')
    args.namespace = _namespace(parser, args.namespace)
    if args.controllers is None:
        args.controllers = ','.join([*CONTROLLERS] + ([TUNED] if args.tune != 'none' else []))
    args.external = _external(parser, args.controllers)
    if args.tune == 'none' and TUNED in args.controllers.split(','):
        parser.error(f'--controllers {TUNED} needs a tuning step: drop --tune none')
    if args.live_port is not None and not args.live:
        parser.error('--live-port is the live view\'s port: add --live')
    args.live_port = LIVE_PORT if args.live_port is None else args.live_port
    if args.live and not _port_free(args.live_port):
        parser.error(f'--live-port {args.live_port}: the port is in use on 127.0.0.1; choose '
                     'another, or 0 for a free one')
    controllers = [*CONTROLLERS, TUNED, *([args.controllers] if args.external else [])]
    for option, chosen, allowed in (('--roads', args.roads, ROADS),
                                    ('--controllers', args.controllers, controllers)):
        unknown = [name for name in chosen.split(',') if name not in allowed]
        if unknown:
            parser.error(f'{option}: unknown {", ".join(unknown)}; allowed: '
                         + ', '.join(allowed))
    if not (math.isfinite(args.duration) and args.duration > 0):
        parser.error(f'--duration {args.duration} must be a number of seconds > 0')
    low, high = DT_RANGE
    if not (math.isfinite(args.dt) and low <= args.dt <= high):
        parser.error(f'--dt {args.dt} must be within [{low}, {high}] s')
    return args


EXTERNAL = 'external:'
"""``--controllers external:NODE``: the user's own controller node ``NODE`` of the set."""


def _external(parser, controllers: str) -> str:
    """The node name of an ``external:NODE`` controller ('' if none), or a usage error: it
    must come alone, since two controllers in one set would both answer the plant."""
    import re

    chosen = controllers.split(',')
    external = [name for name in chosen if name.startswith(EXTERNAL)]
    if not external:
        return ''
    if len(chosen) > 1:
        parser.error(f'--controllers {controllers}: {EXTERNAL}NODE runs alone (two '
                     'controllers in one set would both answer the plant); run the others '
                     'in another run')
    node = external[0][len(EXTERNAL):]
    if not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]{0,254}', node):
        parser.error(f'--controllers {external[0]!r}: NODE must be a ROS node name (letters, '
                     'digits and _, not starting with a digit)')
    return node


def _namespace(parser, namespace: str) -> str:
    """``--namespace`` made absolute ('sil' is '/sil'), or a usage error naming what is wrong."""
    from rclpy.exceptions import InvalidNamespaceException
    from rclpy.validate_namespace import validate_namespace

    absolute = namespace if namespace.startswith('/') else '/' + namespace
    try:
        validate_namespace(absolute)
    except InvalidNamespaceException as exc:
        reason = str(exc).splitlines()[0].split(': ', 1)[-1].rstrip(':')
        parser.error(f'--namespace {namespace!r} is not a ROS namespace: {reason}')
    return absolute


def _episode_line(name, result, controller: str) -> str:
    status = result.status
    return (f'{name}: {status.outcome.value}, {status.steps} steps in {status.wall_time:.2f} s '
            f'({status.steps / max(status.wall_time, 1e-9):.0f} steps/s), {controller}')


def _start_recorder(args, bag, log_dir, command_line):
    names = topics.in_namespace(args.namespace, topics.RECORDED_TOPICS)
    custom = [f'qc.sil.command_line={command_line}', f'qc.sil.roads={args.roads}',
              f'qc.sil.controllers={args.controllers}', f'qc.sil.dt={args.dt}',
              f'qc.sil.duration={args.duration}', f'qc.sil.namespace={args.namespace}']
    return start_node('qc_bag', 'record', [*names, '-o', bag, '--custom-data', *custom],
                      os.path.join(log_dir, 'record.log'), name='record')


LIVE_PORT = 8765  # qc_live's own default


def _port_free(port) -> bool:
    """True if ``port`` (0: any) can be listened on at 127.0.0.1 now (checked before the run
    starts any node; the live node reports a port taken meanwhile itself)."""
    import socket

    with socket.socket() as probe:
        try:
            probe.bind(('127.0.0.1', port))
        except OSError:
            return False
    return True


def _start_live(args, log_dir, spinner):
    """``ros2 run qc_live live`` on the set's namespace; (process, URL) once it serves, or
    (process, None) with the reason in its log."""
    from qc_live.live_node import SERVING

    live = start_node('qc_live', 'live', ros_args(parameters={
        'namespace': args.namespace, 'port': args.live_port}),
        os.path.join(log_dir, 'live.log'), name='live')
    if not live.wait_for_output(SERVING, args.connect_timeout, spinner.spin_some):
        return live, None
    line = next(line for line in live.log().splitlines() if SERVING in line)
    return live, line.split(SERVING, 1)[1].split()[0]


def _live_failure(live, timeout) -> str:
    """Why the live view did not serve: its error line if it exited, else a timeout."""
    if live.process.poll() is None:
        return f'the live view did not serve within {timeout:g} s; its output is in {live.log_path}'
    lines = [line.strip() for line in live.log().splitlines() if line.strip()]
    return (f'the live view failed: {lines[-1]}' if lines else
            f'the live view exited with status {live.process.returncode}')


class _PlantRecorder:
    """The plant writing the bag itself (``record_bag``): the same topics as the external
    recorder's, with nothing more reading the streams. Between episodes, so it applies at
    once."""

    def __init__(self, client, bag, log_dir):
        self.client, self.bag, self.recording = client, bag, False
        self.log_path = log_dir  # where the plant's output, which says why, is
        client.set_parameters('plant', {'record_topics': list(topics.RECORDED_TOPICS),
                                        'record_bag': bag})
        self.recording = True

    def stop(self) -> int:
        """Close the bag (summary and metadata.yaml); 0 if it is complete."""
        if self.recording:
            self.recording = False
            self.client.set_parameters('plant', {'record_bag': ''})
        return 0 if os.path.isfile(os.path.join(self.bag, 'metadata.yaml')) else 1


def _tune(args, spinner, log_dir):
    """Run the tuner on a node set of its own (so the recorded set's streams carry no tuning
    episodes); print its progress; return (result path, tuned case)."""
    from qc_client.processes import ros_args
    from qc_client.sil_client import SilError
    from qc_tuner.comparison import verdict_lines
    from qc_tuner.results import read_result
    from qc_tuner.suspensions import table_lines

    size = dict(TUNING[args.tune])
    for name in ('population', 'iterations'):
        size[name] = getattr(args, f'tune_{name}') or size[name]
    output = os.path.join(log_dir, 'tuning.yaml')
    namespace = args.namespace.rstrip('/') + '_tuning'
    limit = ''
    if args.tune in FORCE_LIMITED:
        size['force_limit'] = _lqr_peak_force()
        limit = (f', peak force at most {size["force_limit"]:.0f} N (the larger plain LQR '
                 'design\'s)')
    objective = TUNING_TEXT.get(args.tune, 'ITSE of z1 - zr')
    print(f'tuning over DDS on {namespace}: {size["population"]} particles x '
          f'{size["iterations"]} iterations, {size.get("search_space", "gains")} on the '
          f'{size.get("state_convention", "absolute")} state, '
          f'{", ".join(size.get("roads", ["pothole"]))}, {objective}{limit}', flush=True)
    workers = SetProcesses(namespace, plant={'autostart': False}, log_dir=log_dir,
                           config_dir=config_dir())
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        **size, 'seed': args.tune_seed, 'workers': [namespace], 'output': output,
        'record_best': False}, [os.path.join(config_dir(), 'tuner.yaml')]),
        os.path.join(log_dir, 'tuner.log'), name='tuner')
    printed = 0
    try:
        while tuner.process.poll() is None:
            spinner.spin_some(0.2)
            lines = tuner.log().splitlines()
            for line in lines[printed:]:
                if any(word in line for word in ('iteration ', 'pareto: ', 'fitted ',
                                                 'validation: ', 'confirmed ', 'LOSE')):
                    print('  ' + line.split('[tuner]: ', 1)[-1], flush=True)
            printed = len(lines)
    finally:
        tuner.stop()
        workers.stop()
    if tuner.process.returncode != 0:
        raise SilError(f'the tuner failed ({tuner.process.returncode}); its output is in '
                       f'{tuner.log_path}')
    result = read_result(output)
    what = 'ITSE' if result['objective'] == 'itse' else f'{result["objective"]} cost'
    law = (result.get('best_parameters') or {}).get('/controller:ride_weights')
    tuned = (f'law preview_lq, ride_weights = [{", ".join(f"{w:.4g}" for w in law)}]' if law
             else f'K = {written(list(result["best_gains"]))}')
    print(f'tuned: {what} {result["best_cost"]:.6g}, {tuned}; measured over DDS:', flush=True)
    for line in verdict_lines(result):
        print(f'  {line}', flush=True)
    if result.get('suspensions'):
        for line in table_lines(result['suspensions']['rows']):
            print(f'  {line}', flush=True)
    print('', flush=True)
    return result, tuned_controller(result['best_gains'],
                                    result['settings']['state_convention'],
                                    result['settings'].get('plant'), law)


def _law_text(controller: dict) -> str:
    """What the controller ran, as an episode line says it."""
    if controller.get('law', 'state_feedback') != 'state_feedback':
        from qc_analysis.controller_text import describe_controller

        return describe_controller(controller)
    return f'K = [{", ".join(f"{k:.5g}" for k in controller["gains"])}]'


def _lqr_peak_force() -> float:
    """The larger peak |u| of the two plain LQR designs on the tuning episode (the tuner's
    parameter file), computed offline: the same to 1e-9 as over DDS."""
    import yaml

    from qc_road.road_parameters import road_from_parameters
    from qc_tuner.baselines import LQR_BASELINES, baseline_designs
    from qc_tuner.episode_spec import EpisodeSpec
    from qc_tuner.offline import offline_metrics

    with open(os.path.join(config_dir(), 'tuner.yaml'), encoding='utf-8') as f:
        values = yaml.safe_load(f)['/**/tuner']['ros__parameters']
    spec = EpisodeSpec(values['vehicle'], road=road_from_parameters(values, 'road.'),
                       dt=values['dt'], duration=values['duration'],
                       itse_signal=values['itse_signal'])
    designs = baseline_designs(spec.vehicle)
    return max(float(offline_metrics(replace(spec, state_convention=designs[name][1]),
                                     [designs[name][0]])['force_peak'][0])
               for name in LQR_BASELINES)


@entry_point('sil', hold=True)
def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parse_args(argv)
    # SIGTERM as Ctrl-C, to stop the node processes; both held until they are in the try below
    signal.signal(signal.SIGTERM, interrupts.on_signal)
    try:
        bag, log_dir = prepare_run('sil', args.recordings, args.run_name, args.log_dir)
    except RunSetupError as exc:
        raise BadInput(str(exc)) from None

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from qc_client.sil_client import SilClient, SilError
    from qc_common.spin import make_hot_group, spinner_for

    started = time.monotonic()
    command_line = shlex.join(['ros2', 'run', 'qc_bringup', 'sil', *argv])
    plant = {'autostart': False, 'duration': args.duration, 'dt': args.dt}
    nodes = SetProcesses(args.namespace, plant=plant, log_dir=log_dir, config_dir=config_dir(),
                         with_controller=not args.external)
    recorder = client = spinner = node = live = None
    try:
        interrupts.release()
        rclpy.init(args=[])
        node = rclpy.create_node('sil_runner')
        spinner = spinner_for(node, make_hot_group())
        client = SilClient(node, spinner, args.namespace, collect=False)
        controller_node = args.external or 'controller'
        try:
            client.wait_until_connected(args.connect_timeout, ('road', 'plant', controller_node))
        except SilError as exc:
            if args.external:
                exc = (f'{exc} (start your controller in the namespace: ros2 run PKG EXE '
                       f'--ros-args -r __ns:={args.namespace} -r __node:={args.external})')
            print(f'sil: {exc}; node output is in {log_dir} '
                  f'(exited: {nodes.exited() or "none"})', file=sys.stderr)
            return 1
        if args.live:
            live, url = _start_live(args, log_dir, spinner)
            if url is None:
                print(f'sil: {_live_failure(live, args.connect_timeout)}', file=sys.stderr)
                return 1
            from ament_index_python.packages import get_package_share_directory
            layout = os.path.join(get_package_share_directory('qc_live'), 'quarter_car.json')
            print(f'live view: {url} (Foxglove: Open connection > Foxglove WebSocket; layout '
                  f'{layout})', flush=True)
        controllers = dict(CONTROLLERS)
        tuning = None
        if TUNED in args.controllers.split(','):  # first: the bag holds the comparison runs
            tuning, controllers[TUNED] = _tune(args, spinner, log_dir)
        release_run(bag)
        if args.recorder == 'plant':
            recorder = _PlantRecorder(client, bag, log_dir)
        else:
            recorder = _start_recorder(args, bag, log_dir, command_line)
            # spinning meanwhile: the recorder must see the settings publisher matched
            if not recorder.wait_for_output(RECORDER_READY, args.connect_timeout,
                                            spinner.spin_some):
                print(f'sil: {_recorder_failure(recorder, args.connect_timeout)}',
                      file=sys.stderr)
                return 1
        print(f'quarter-car SIL: road, plant, {controller_node} in {args.namespace} over DDS; '
              f'dt {args.dt:g} s, {args.duration:g} s episodes; recording to {bag}; node logs in '
              f'{log_dir}\n')
        for road_name in args.roads.split(','):
            client.set_parameters('road', ROADS[road_name].parameters)
            for controller_name in args.controllers.split(','):
                if args.external:
                    _run_external(client, args, road_name, command_line)
                    continue
                case = controllers[controller_name]
                client.set_parameters('plant', case.plant_parameters())
                client.set_parameters('controller', case.parameters)
                settings = client.node_settings()
                name = f'{road_name}_{controller_name}'
                client.announce_settings(name, settings, command_line=command_line,
                                         road_case=road_name, controller_case=controller_name)
                result = client.run_episode(name)
                print(_episode_line(name, result, _law_text(settings['controller'])), flush=True)
        # the recorder takes what is still queued, then closes the bag
        if recorder.stop() != 0:
            print(f'sil: the recorder failed; its output is in {recorder.log_path}',
                  file=sys.stderr)
            return 1
        recorder = None  # closed
        if tuning is not None:
            shutil.copy(os.path.join(log_dir, 'tuning.yaml'), os.path.join(bag, 'tuning.yaml'))
            for key, name, what in (('pareto_plot', 'tuning_pareto.png',
                                     'Pareto front of the tuning'),
                                    ('linear_plot', 'tuning_linear.png',
                                     'linear view of the tuned gains and the baselines')):
                if tuning.get(key):
                    shutil.copy(tuning[key], os.path.join(bag, name))
                    print(f'{what}: {os.path.join(bag, name)}')
        from qc_analysis.report import build_report  # matplotlib: not for a refused start

        report = build_report([bag], os.path.join(bag, 'report'))
        print('\n' + report.markdown)
        print('plots:\n' + '\n'.join(f'  {path}' for path in report.plots))
        print(f'report: {report.paths[0]}; bag: {bag}')
        print(f'done in {time.monotonic() - started:.1f} s')
        return 0
    except SilError as exc:
        print(f'sil: {exc}', file=sys.stderr)
        return 1
    except ValueError as exc:  # the report could not read the bag
        print(f'sil: {exc}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        if isinstance(recorder, _PlantRecorder):  # interrupted: the plant closes its bag
            recorder = None                       # when it is stopped, below
        for release in (client and client.close, spinner and spinner.shutdown,
                        node and node.destroy_node):
            if release:
                release()
        rclpy.try_shutdown()
        if recorder is not None:
            recorder.stop()
        if live is not None:
            live.stop()
        nodes.stop()
        release_run(bag)


def _run_external(client, args, road_name, command_line) -> None:
    """One episode of the user's controller on the ideal car; its parameters recorded with
    the others'."""
    from qc_bringup.scenarios import PLANT_IDEAL

    client.set_parameters('plant', PLANT_IDEAL)
    settings = client.node_settings(nodes=('road', 'plant', args.external))
    name = f'{road_name}_external_{args.external}'
    client.announce_settings(name, settings, command_line=command_line, road_case=road_name,
                             controller_case=f'{EXTERNAL}{args.external}',
                             external_controller=args.external)
    print(_episode_line(name, client.run_episode(name), 'your controller '
                        f'{args.namespace.rstrip("/")}/{args.external}'), flush=True)


def _recorder_failure(recorder, timeout) -> str:
    """Why the recorder did not get ready: its own error line if it exited, else a timeout."""
    if recorder.process.poll() is not None:
        errors = [line for line in recorder.log().splitlines() if ': error: ' in line]
        if errors:
            return f'the recorder failed: {errors[-1].strip()}'
        return (f'the recorder exited with status {recorder.process.returncode}; its output is '
                f'in {recorder.log_path}')
    return (f'the recorder did not match every topic within {timeout:g} s; its output is in '
            f'{recorder.log_path}')


if __name__ == '__main__':
    raise SystemExit(main())
