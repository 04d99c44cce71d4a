"""Benchmark: the rclpy ping-pong ceiling and the lock-step SIL rate, measured in one run.

    python bench/bench.py [--steps 10000] [--repeats 3] [--episodes 3]

(a) two-process ping-pong of 8 doubles on reliable QoS, with the nodes' spin loop
(``LockstepSpinner``), its public fallback (``ExecutorSpinner``, rclpy's EventsExecutor), a raw
rclpy wait set and the stock SingleThreadedExecutor;
(b) steps/s of road + plant + controller as three ``ros2 run`` processes (closed loop, pothole),
timed by the plant itself, in episodes alternating without and with a recorder (``ros2 run
qc_bag record`` of the three streams and the status) on the same node set; for the recorded
ones, the messages it dropped (must be 0) and the bytes/s it wrote; and each node's resident
memory after every episode.
Prints the figures, the ratio SIL steps/s / wait-set round trips/s (target >= 0.7) and the
recorder's cost, 1 - recorded / unrecorded steps/s (target <= 10 %).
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


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process and its reaped children so far [s]."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return sum(int(v) for v in fields[11:15]) / os.sysconf('SC_CLK_TCK')


def bench_environment(prefix: str, domain: str):
    """(log dir, environment) of a bench run: local discovery, its domain unless one is set,
    logs in a new temporary directory; also applied to this process."""
    log_dir = tempfile.mkdtemp(prefix=prefix)
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('ROS_DOMAIN_ID', domain)
    env.setdefault('ROS_LOG_DIR', log_dir)
    env['PYTHONUNBUFFERED'] = '1'
    os.environ.update(env)
    return log_dir, env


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


RECORDED = ('/road_profile', '/state', '/actuator_force', '/episode_status')


def _recorded_episode(client, spinner, name, env, log_dir):
    """Run one episode with a recorder on; (status, dropped, bytes/s written)."""
    import yaml

    from qc_bag.record import RECORDER_READY
    from qc_client.processes import start_node

    bag = os.path.join(log_dir, f'bag_{name}')
    recorder = start_node('qc_bag', 'record', [*RECORDED, '-o', bag],
                          os.path.join(log_dir, f'record_{name}.log'), env)
    try:
        recorder.wait_for_output(RECORDER_READY, 30.0, spinner.spin_some)
        cpu_before = cpu_seconds(recorder.process.pid)
        status = client.run_episode(name).status
        cpu = cpu_seconds(recorder.process.pid) - cpu_before
    finally:
        code = recorder.stop()
    if code != 0:
        raise RuntimeError(f'recorder exited {code}: {recorder.log()}')
    with open(os.path.join(bag, 'metadata.yaml')) as f:
        meta = yaml.safe_load(f)['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    # every state the plant published, and the controller's answer to each
    dropped = (max(0, status.states - counts.get('/state', 0))
               + max(0, status.states - counts.get('/actuator_force', 0)))
    size = sum(e.stat().st_size for e in os.scandir(bag) if e.name.endswith('.mcap'))
    return status, dropped, size / status.wall_time, cpu / status.wall_time


def sil_rate(steps: int, episodes: int, env, log_dir: str):
    from qc_client.processes import SetProcesses
    from qc_client.sil_client import SilClient
    from qc_common.spin import make_hot_group, spinner_for

    dt = 0.001
    rates, memory = {'off': [], 'on': []}, []
    dropped, written, recorder_cpu = [], [], []
    with SetProcesses(road={'profile': 'pothole'},
                      plant={'autostart': False, 'dt': dt, 'duration': steps * dt},
                      controller={'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4},
                      log_dir=log_dir, env=env) as nodes:
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('bench_sil', context=context)
        hot_group = make_hot_group()
        spinner = spinner_for(node, hot_group)
        client = SilClient(node, spinner, collect=False)
        try:
            client.wait_until_connected(30.0)
            for i in range(episodes):
                status = client.run_episode(f'bench_{i}').status
                rates['off'].append(status.steps / status.wall_time)
                memory.append({n.name: rss_mib(n.process.pid) for n in nodes.nodes})
                status, lost, bytes_per_s, cpu = _recorded_episode(
                    client, spinner, f'bench_rec_{i}', env, log_dir)
                recorder_cpu.append(cpu)
                rates['on'].append(status.steps / status.wall_time)
                dropped.append(lost)
                written.append(bytes_per_s)
        finally:
            client.close()
            spinner.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)
    return rates, memory, dropped, written, recorder_cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--steps', type=int, default=10000, help='steps per SIL episode')
    parser.add_argument('--episodes', type=int, default=3,
                        help='SIL episodes without, and as many with, the recorder')
    parser.add_argument('--round-trips', type=int, default=10000)
    parser.add_argument('--repeats', type=int, default=3, help='ping-pong runs per style')
    args = parser.parse_args()

    log_dir, env = bench_environment('qc_bench_', '42')

    print(f'machine: {os.cpu_count()} cores; ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}; logs {log_dir}')
    ping = {}
    for style in ('waitset', 'spinner', 'events', 'executor'):
        runs = [pingpong(style, args.round_trips, env) for _ in range(args.repeats)]
        ping[style] = statistics.median(runs)
        print(f'ping-pong {style:9s}: {ping[style]:7.0f} round trips/s '
              f'(median of {args.repeats}: {", ".join(f"{r:.0f}" for r in runs)})')
    start = time.monotonic()
    rates, memory, dropped, written, recorder_cpu = sil_rate(args.steps, args.episodes, env,
                                                             log_dir)
    sil = statistics.median(rates['off'])
    recorded = statistics.median(rates['on'])
    for label, runs in (('SIL lock-step     ', rates['off']),
                        ('SIL, recorder on  ', rates['on'])):
        print(f'{label}: {statistics.median(runs):7.0f} steps/s (median of {len(runs)} episodes '
              f'of {args.steps} steps: {", ".join(f"{r:.0f}" for r in runs)})')
    print(f'({time.monotonic() - start:.1f} s with start-up; episodes alternate off, on)')
    print(f'ratio SIL / wait-set ping-pong: {sil / ping["waitset"]:.2f} (target >= 0.70)')
    print(f'ratio SIL / spinner ping-pong : {sil / ping["spinner"]:.2f}')
    print(f'recorder cost: {100 * (1 - recorded / sil):.1f} % of the lock-step rate '
          f'(target <= 10 %); dropped {sum(dropped)} messages (target 0; per episode '
          f'{dropped}); wrote {statistics.median(written) / 1024:.0f} KiB/s (median); recorder '
          f'used {100 * statistics.median(recorder_cpu):.0f} % of a core')
    for i, sample in enumerate(memory):
        print(f'RSS after episode {i + 1}: '
              + ', '.join(f'{name} {mib:.1f} MiB' for name, mib in sample.items()))


if __name__ == '__main__':
    main()
