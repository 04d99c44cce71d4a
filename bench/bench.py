"""Benchmark: the rclpy ping-pong ceiling and the lock-step SIL rate, measured in one run.

    python bench/bench.py [--steps 10000] [--repeats 3] [--episodes 3]

(a) two-process ping-pong of 8 doubles on reliable QoS, with the nodes' spin loop
(``LockstepSpinner``), a raw rclpy wait set and the stock SingleThreadedExecutor;
(b) steps/s of road + plant + controller as three ``ros2 run`` processes (closed loop, pothole),
timed by the plant itself; and each node's resident memory after every episode.
Prints the figures and the ratio SIL steps/s / wait-set round trips/s (target >= 0.7).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import rclpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def rss_mib(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    return float('nan')


def pingpong(style: str, round_trips: int, env) -> float:
    script = os.path.join(HERE, 'pingpong.py')
    echo = subprocess.Popen([sys.executable, script, '--role', 'echo', '--style', style],
                            env=env, start_new_session=True)
    try:
        out = subprocess.run([sys.executable, script, '--role', 'ping', '--style', style,
                              '--round-trips', str(round_trips)], env=env, check=True,
                             capture_output=True, text=True, timeout=300).stdout
    finally:
        os.killpg(echo.pid, 2)
        echo.wait(timeout=10)
    return json.loads(out.strip().splitlines()[-1])['round_trips_per_s']


def sil_rate(steps: int, episodes: int, env, log_dir: str):
    from qc_bringup.processes import SetProcesses
    from qc_common.sil_client import SilClient
    from qc_common.spin import LockstepSpinner

    dt = 0.001
    rates, memory = [], []
    with SetProcesses(road={'profile': 'pothole'},
                      plant={'autostart': False, 'dt': dt, 'duration': steps * dt},
                      controller={'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4},
                      log_dir=log_dir, env=env) as nodes:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('bench_sil', context=context)
        hot_group = LockstepSpinner.make_hot_group()
        spinner = LockstepSpinner(node, hot_group)
        client = SilClient(node, spinner, collect=False)
        try:
            client.wait_until_connected(30.0)
            for i in range(episodes):
                status = client.run_episode(f'bench_{i}').status
                rates.append(status.steps / status.wall_time)
                memory.append({n.name: rss_mib(n.process.pid) for n in nodes.nodes})
        finally:
            client.close()
            spinner.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)
    return rates, memory


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--steps', type=int, default=10000, help='steps per SIL episode')
    parser.add_argument('--episodes', type=int, default=3, help='SIL episodes')
    parser.add_argument('--round-trips', type=int, default=10000)
    parser.add_argument('--repeats', type=int, default=3, help='ping-pong runs per style')
    args = parser.parse_args()

    log_dir = tempfile.mkdtemp(prefix='qc_bench_')
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', '42')
    env.setdefault('ROS_LOG_DIR', log_dir)
    os.environ.update(env)

    print(f'machine: {os.cpu_count()} cores; ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}; logs {log_dir}')
    ping = {}
    for style in ('waitset', 'spinner', 'executor'):
        runs = [pingpong(style, args.round_trips, env) for _ in range(args.repeats)]
        ping[style] = statistics.median(runs)
        print(f'ping-pong {style:9s}: {ping[style]:7.0f} round trips/s '
              f'(median of {args.repeats}: {", ".join(f"{r:.0f}" for r in runs)})')
    start = time.monotonic()
    rates, memory = sil_rate(args.steps, args.episodes, env, log_dir)
    sil = statistics.median(rates)
    print(f'SIL lock-step     : {sil:7.0f} steps/s (median of {len(rates)} episodes of '
          f'{args.steps} steps: {", ".join(f"{r:.0f}" for r in rates)}; '
          f'{time.monotonic() - start:.1f} s with start-up)')
    print(f'ratio SIL / wait-set ping-pong: {sil / ping["waitset"]:.2f} (target >= 0.70)')
    print(f'ratio SIL / spinner ping-pong : {sil / ping["spinner"]:.2f}')
    for i, sample in enumerate(memory):
        print(f'RSS after episode {i + 1}: '
              + ', '.join(f'{name} {mib:.1f} MiB' for name, mib in sample.items()))


if __name__ == '__main__':
    main()
