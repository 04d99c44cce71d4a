"""Where a lock-step step's time goes: py-spy samples of the plant and the controller during one
long episode, printed as the lines with the most own time.

    python bench/profile_step.py [--steps 40000] [--seconds 7] [--top 8] [--out DIR]

Road, plant and controller run as three ``ros2 run`` processes (closed loop, pot-hole, dt 1 ms);
after a warm-up episode, py-spy (``pip install py-spy``) records each of plant and controller
at 200 Hz, active samples only, for ``--seconds`` of a long episode. A line's share is of that
process's active samples: the spinner's polling lines are its wait for the other side (it polls
instead of blocking), the rest is the step's own work, C calls included (a publish's DDS write
shows on the Python line that calls it).
"""

import argparse
import collections
import os
import shutil
import subprocess
import sys

import rclpy

from bench import bench_environment  # bench/ is this script's directory, on sys.path
from qc_client.processes import SetProcesses
from qc_client.sil_client import SilClient
from qc_common.spin import make_hot_group, spinner_for

DT = 0.001


def own_time(raw_path: str, top: int) -> list:
    """(share of samples, frame) of the ``top`` frames with the most own samples."""
    counts, total = collections.Counter(), 0
    with open(raw_path) as raw:
        for line in raw:
            stack, _, samples = line.rstrip().rpartition(' ')
            counts[stack.split(';')[-1]] += int(samples)
            total += int(samples)
    return [(n / total, frame) for frame, n in counts.most_common(top)], total


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=40000, help='steps of the profiled episode')
    parser.add_argument('--seconds', type=int, default=7, help='how long py-spy records')
    parser.add_argument('--top', type=int, default=8, help='lines printed per process')
    parser.add_argument('--out', default=None, help='keep the raw samples in this directory')
    args = parser.parse_args()
    if shutil.which('py-spy') is None:
        print('profile_step.py: py-spy is not on PATH: pip install py-spy', file=sys.stderr)
        return 2
    log_dir, env = bench_environment('qc_profile_', '57')
    out = args.out or log_dir
    with SetProcesses(road={'profile': 'pothole'},
                      plant={'autostart': False, 'dt': DT, 'duration': args.steps * DT},
                      controller={'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4},
                      log_dir=log_dir, env=env) as nodes:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('bench_profile', context=context)
        client = SilClient(node, spinner_for(node, make_hot_group()), collect=False)
        try:
            client.wait_until_connected(30.0)
            client.run_episode('bench_profile_warm_up')
            spies = {n.name: subprocess.Popen(
                ['py-spy', 'record', '--subprocesses', '--nonblocking', '-r', '200',
                 '-d', str(args.seconds), '--format', 'raw',
                 '-o', os.path.join(out, f'{n.name}.raw'), '-p', str(n.process.pid)],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                for n in nodes.nodes if n.name in ('plant', 'controller')}
            status = client.run_episode('bench_profile').status
            for spy in spies.values():
                spy.wait()
        finally:
            node.destroy_node()
            rclpy.shutdown(context=context)
    print(f'episode: {status.steps / status.wall_time:.0f} steps/s; raw samples in {out}')
    for name in spies:
        lines, total = own_time(os.path.join(out, f'{name}.raw'), args.top)
        print(f'{name} ({total} active samples):')
        for share, frame in lines:
            print(f'  {100 * share:5.1f} %  {frame}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
