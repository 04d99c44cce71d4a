"""``ros2 run qc_bringup sil``: the main job.

Starts road, plant and controller as three ``ros2 run`` processes talking over DDS, runs the
paper's three roads (pothole, speed bump, rough) with each controller (open loop, LQR on the
absolute state, LQR on the deflection state), and prints a table of time-response figures per
run. Roads and gains are switched between episodes through the nodes' parameter services,
exactly as a user or the tuner would.
"""

import argparse
import math
import os
import signal
import sys
import tempfile
import time

import numpy as np

from qc_bringup.processes import SetProcesses
from qc_bringup.response_metrics import response_metrics
from qc_bringup.scenarios import CONTROLLERS, ROADS
from qc_plant.plant_node import DT_RANGE

__all__ = ['format_run', 'main']


def _parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='ros2 run qc_bringup sil', description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--roads', default=','.join(ROADS),
                        help=f'comma-separated roads (default: all of {", ".join(ROADS)})')
    parser.add_argument('--controllers', default=','.join(CONTROLLERS),
                        help='comma-separated controllers (default: all of '
                             f'{", ".join(CONTROLLERS)})')
    parser.add_argument('--duration', type=float, default=5.0, help='episode length [s]')
    parser.add_argument('--dt', type=float, default=0.001, help='sample time [s]')
    parser.add_argument('--namespace', default='/sil', help='namespace of the node set')
    parser.add_argument('--log-dir', default=None, help="where the nodes' output goes")
    parser.add_argument('--connect-timeout', type=float, default=30.0,
                        help='how long to wait for the nodes to connect [s]')
    args = parser.parse_args(argv)
    for option, chosen, allowed in (('--roads', args.roads, ROADS),
                                    ('--controllers', args.controllers, CONTROLLERS)):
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


def _figure(value, unit_scale=1.0):
    return '—' if math.isnan(value) else f'{value * unit_scale:.4g}'


def format_run(title, result, onset, settles=True) -> str:
    """The table of one run: z1 and z1 - z2 figures and the peak force."""
    t = result.time
    z1, z2 = result.positions[:, 0], result.positions[:, 1]
    lines = [title,
             f'  {"signal":<12} {"peak":>10} {"t_peak":>8} {"trough":>10} {"t_trough":>8} '
             f'{"settle2%":>8} {"rise":>8}',
             f'  {"":<12} {"[mm]":>10} {"[s]":>8} {"[mm]":>10} {"[s]":>8} {"[s]":>8} {"[s]":>8}']
    for name, values in (("z1", z1), ("z1 - z2", z1 - z2)):
        m = response_metrics(t, values, onset, settles=settles)
        lines.append(f'  {name:<12} {_figure(m.peak, 1e3):>10} {_figure(m.peak_time):>8} '
                     f'{_figure(m.trough, 1e3):>10} {_figure(m.trough_time):>8} '
                     f'{_figure(m.settling_time):>8} {_figure(m.rise_time):>8}')
    force = np.nanmax(np.abs(result.force)) if result.force.size else math.nan
    lines.append(f'  peak |u| = {_figure(force)} N; {result.status.steps} steps in '
                 f'{result.status.wall_time:.2f} s wall '
                 f'({result.status.steps / max(result.status.wall_time, 1e-9):.0f} steps/s)')
    lines.append('  (times from the road event; rise 10-90 %, — where not defined)')
    return '\n'.join(lines)


def _interrupt(signum, frame):
    raise KeyboardInterrupt()


def main(argv=None):
    args = _parse_args(sys.argv[1:] if argv is None else argv)
    signal.signal(signal.SIGTERM, _interrupt)  # stop the node processes on SIGTERM too
    from qc_common.node_main import check_environment

    error = check_environment()
    if error:
        print(f'sil: {error}', file=sys.stderr)
        return 2
    log_dir = args.log_dir or tempfile.mkdtemp(prefix='qc_sil_')
    os.makedirs(log_dir, exist_ok=True)
    os.environ.setdefault('ROS_LOG_DIR', os.path.join(log_dir, 'ros'))

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from qc_common.sil_client import SilClient, SilError
    from qc_common.spin import LockstepSpinner

    started = time.monotonic()
    plant = {'autostart': False, 'duration': args.duration, 'dt': args.dt}
    nodes = SetProcesses(args.namespace, plant=plant, log_dir=log_dir)
    client = spinner = node = None
    try:
        rclpy.init(args=[])
        node = rclpy.create_node('sil_runner')
        spinner = LockstepSpinner(node, LockstepSpinner.make_hot_group())
        client = SilClient(node, spinner, args.namespace)
        try:
            client.wait_until_connected(args.connect_timeout)
        except SilError as exc:
            print(f'sil: {exc}; node output is in {log_dir} '
                  f'(exited: {nodes.exited() or "none"})', file=sys.stderr)
            return 1
        print(f'quarter-car SIL: road, plant, controller in {args.namespace} over DDS; '
              f'dt {args.dt} s, {args.duration} s episodes; node logs in {log_dir}\n')
        for road_name in args.roads.split(','):
            road = ROADS[road_name]
            client.set_parameters('road', road.parameters)
            for controller_name in args.controllers.split(','):
                controller = CONTROLLERS[controller_name]
                client.set_parameters('controller', controller.parameters)
                gains = client.get_parameters('controller', ['gains'])['gains']
                result = client.run_episode(f'{road_name}_{controller_name}')
                title = (f'{road_name} / {controller_name}: {result.outcome.value}, '
                         f'K = [{", ".join(f"{k:.5g}" for k in gains)}]')
                print(format_run(title, result, road.onset, road.settles) + '\n', flush=True)
        print(f'done in {time.monotonic() - started:.1f} s')
        return 0
    except SilError as exc:
        print(f'sil: {exc}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        for release in (client and client.close, spinner and spinner.shutdown,
                        node and node.destroy_node):
            if release:
                release()
        rclpy.try_shutdown()
        nodes.stop()


if __name__ == '__main__':
    raise SystemExit(main())
