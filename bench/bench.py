"""Benchmark: the rclpy ping-pong ceiling and the lock-step SIL rate, measured in one run.

    python bench/bench.py [--steps 10000] [--repeats 3] [--episodes 5]

(a) two-process ping-pong of 8 doubles on reliable QoS, with the nodes' spin loop
(``LockstepSpinner``), its public fallback (``ExecutorSpinner``, rclpy's EventsExecutor), a raw
rclpy wait set and the stock SingleThreadedExecutor;
(b) steps/s of road + plant + controller as three ``ros2 run`` processes (closed loop, pothole),
timed by the plant itself, in rounds on the same node set: an episode with nothing, then one with
the plant's own recorder (``record_bag``); one with nothing, then one with an external recorder
(``ros2 run qc_bag record``), both of the three streams and the status; one with nothing, then
one with ``ros2 run qc_live live`` and a Foxglove protocol client (tools/foxglove_client)
subscribed to every channel. For the recorded ones, the messages the bag misses (must be 0) and
the bytes/s written; for the live one, the client's share of the states and the CPU of the live
node and the client; and each node's resident memory after every round.
Each round starts with episodes of COLD_STEPS steps back to back, as a tuner runs them: their
rate over the long episode's right after them is what an episode's start costs (its first steps
after the idle gap between episodes, and the start itself; target >= 0.85).
The wait-set and spinner ping-pongs run again after the episodes: the ratios are over the median
of the runs before and after, since the ceilings drift by tens of percent within minutes.
Prints the figures, the ratio SIL steps/s / wait-set round trips/s (target >= 0.7) and the cost
of each recorder and of the live view: 1 - the median over the rounds of its episode's rate over
the one just before it (target <= 10 %).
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


def _bag_counts(bag):
    import yaml

    with open(os.path.join(bag, 'metadata.yaml')) as f:
        meta = yaml.safe_load(f)['rosbag2_bagfile_information']
    size = sum(e.stat().st_size for e in os.scandir(bag) if e.name.endswith('.mcap'))
    return {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']}, size


def _dropped(status, counts):
    """Messages the bag misses: every state the plant published, and the answer to each."""
    return (max(0, status.states - counts.get('/state', 0))
            + max(0, status.states - counts.get('/actuator_force', 0)))


def _external_recorder_episode(client, spinner, name, env, log_dir):
    """One episode with ``ros2 run qc_bag record`` of RECORDED on; (status, dropped, bytes/s
    written, the recorder's share of a core)."""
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
    counts, size = _bag_counts(bag)
    return status, _dropped(status, counts), size / status.wall_time, cpu / status.wall_time


def _plant_recorder_episode(client, name, log_dir):
    """One episode with the plant's own recorder (``record_bag``) on RECORDED; (status, dropped,
    bytes/s written, None: its work is the plant's own and shows in the rate)."""
    bag = os.path.join(log_dir, f'bag_{name}')
    client.set_parameters('plant', {'record_topics': [t.lstrip('/') for t in RECORDED],
                                    'record_bag': bag})
    try:
        status = client.run_episode(name).status
    finally:
        client.set_parameters('plant', {'record_bag': ''})  # closes the bag
    counts, size = _bag_counts(bag)
    return status, _dropped(status, counts), size / status.wall_time, None


CLIENT = os.path.join(HERE, '..', 'tools', 'foxglove_client', 'client.mjs')


class LiveView:
    """``ros2 run qc_live live`` on the bench's set (it reads the plant's tap only while a
    client subscribes, so between live episodes it costs nothing)."""

    def __init__(self, env, log_dir, spinner):
        from qc_client.processes import ros_args, start_node
        from qc_live.live_node import SERVING

        self.log_dir, self.env = log_dir, env
        self.node = start_node('qc_live', 'live', ros_args(parameters={'port': 0}),
                               os.path.join(log_dir, 'live.log'), env)
        if not self.node.wait_for_output(SERVING, 30.0, spinner.spin_some):
            raise RuntimeError(f'qc_live did not start: {self.node.log()}')
        line = next(x for x in self.node.log().splitlines() if SERVING in x)
        self.url = line.split(SERVING, 1)[1].split()[0]

    def episode(self, client, spinner, name):
        """One episode with a Foxglove protocol client subscribed to every channel;
        (status, {topic: messages the client received})."""
        from qc_live.live_node import STREAMING

        # --max-seconds: a client that never connects ends, and so does the wait for its line
        viewer = subprocess.Popen(['node', CLIENT, '--url', self.url, '--count-only',
                                   '--max-seconds', '600'],
                                  stdout=subprocess.PIPE, text=True, env=self.env,
                                  start_new_session=True)
        try:
            first = json.loads(viewer.stdout.readline() or '{}')
            if not first.get('connected'):
                raise RuntimeError(f'the Foxglove client did not connect to {self.url}')
            streamed = self.node.log().count(STREAMING) + len(RECORDED)
            # the live node reads a topic once a client subscribes: wait until all four flow
            if not spinner.spin_until(lambda: self.node.log().count(STREAMING) >= streamed, 30):
                raise RuntimeError(f'qc_live did not stream {RECORDED}: {self.node.log()}')
            cpu_before = (cpu_seconds(self.node.process.pid), cpu_seconds(viewer.pid))
            status = client.run_episode(name).status
            cpu = (cpu_seconds(self.node.process.pid) - cpu_before[0],
                   cpu_seconds(viewer.pid) - cpu_before[1])
        finally:
            os.killpg(viewer.pid, 2)
            out, _ = viewer.communicate(timeout=30)
        counts = next((json.loads(x)['counts'] for x in out.splitlines() if '"counts"' in x), {})
        return status, counts, [c / status.wall_time for c in cpu]

    def stop(self):
        self.node.stop()


COLD_STEPS = 150
"""Steps of the short episodes whose rate is set against a long episode's (a start is slow)."""

MODES = (('off', 'SIL lock-step                '),
         ('plant', 'SIL, in-process recorder on  '),
         ('external', 'SIL, external recorder on    '),
         ('live', 'SIL, live view with a client '))


def sil_rate(steps: int, episodes: int, env, log_dir: str, cold_episodes: int):
    """Episodes in turn: short ones back to back, then without a recorder, with the plant's,
    with the external one, with the live view."""
    from qc_client.processes import SetProcesses
    from qc_client.sil_client import SilClient
    from qc_common.spin import make_hot_group, spinner_for

    dt = 0.001
    rates = {mode: [] for mode, _ in MODES}
    ratios = {mode: [] for mode, _ in MODES[1:]}  # each mode's rate / the episode's before it
    memory, dropped, written, recorder_cpu = [], {'plant': [], 'external': []}, \
        {'plant': [], 'external': []}, []
    viewed, live_cpu = [], []  # the client's share of the states; live node's, client's CPU
    cold = {'rates': [], 'ratios': []}  # the short episodes' rates; their median / the next long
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
        live = None
        try:
            client.wait_until_connected(30.0)
            live = LiveView(env, log_dir, spinner)
            def unrecorded(name):
                status = client.run_episode(name).status
                rates['off'].append(status.steps / status.wall_time)
                return rates['off'][-1]

            for i in range(episodes):
                if cold_episodes:
                    client.set_parameters('plant', {'duration': COLD_STEPS * dt})
                    short = [client.run_episode(f'bench_cold_{i}_{j}').status
                             for j in range(cold_episodes)]
                    client.set_parameters('plant', {'duration': steps * dt})
                    cold['rates'].append(statistics.median(s.steps / s.wall_time for s in short))
                # each mode right after an episode without anything: the pair's ratio is what
                # the mode costs, free of the machine's drift between rounds
                before = unrecorded(f'bench_{i}_a')
                if cold_episodes:
                    cold['ratios'].append(cold['rates'][-1] / before)
                memory.append({n.name: rss_mib(n.process.pid) for n in nodes.nodes})
                status, lost, bytes_per_s, _ = _plant_recorder_episode(
                    client, f'bench_plant_{i}', log_dir)
                rates['plant'].append(status.steps / status.wall_time)
                ratios['plant'].append(rates['plant'][-1] / before)
                dropped['plant'].append(lost)
                written['plant'].append(bytes_per_s)
                before = unrecorded(f'bench_{i}_b')
                status, lost, bytes_per_s, cpu = _external_recorder_episode(
                    client, spinner, f'bench_rec_{i}', env, log_dir)
                recorder_cpu.append(cpu)
                rates['external'].append(status.steps / status.wall_time)
                ratios['external'].append(rates['external'][-1] / before)
                dropped['external'].append(lost)
                written['external'].append(bytes_per_s)
                before = unrecorded(f'bench_{i}_c')
                status, counts, cpu = live.episode(client, spinner, f'bench_live_{i}')
                rates['live'].append(status.steps / status.wall_time)
                ratios['live'].append(rates['live'][-1] / before)
                viewed.append(counts.get('/state', 0) / status.states)
                live_cpu.append(cpu)
        finally:
            if live is not None:
                live.stop()
            client.close()
            spinner.shutdown()
            node.destroy_node()
            rclpy.shutdown(context=context)
    return rates, ratios, memory, dropped, written, recorder_cpu, viewed, live_cpu, cold


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--steps', type=int, default=10000, help='steps per SIL episode')
    parser.add_argument('--episodes', type=int, default=5,
                        help='rounds of SIL episode pairs: one without anything, then one with a '
                             'recorder or the live view, for each of the three')
    parser.add_argument('--round-trips', type=int, default=10000)
    parser.add_argument('--repeats', type=int, default=3, help='ping-pong runs per style')
    parser.add_argument('--cold-episodes', type=int, default=5,
                        help=f'episodes of {COLD_STEPS} steps back to back at the start of each '
                             'round')
    args = parser.parse_args()

    log_dir, env = bench_environment('qc_bench_', '42')

    print(f'machine: {os.cpu_count()} cores; ROS_DOMAIN_ID {env["ROS_DOMAIN_ID"]}; logs {log_dir}')
    ping, ping_runs = {}, {}
    for style in ('waitset', 'spinner', 'events', 'executor'):
        runs = ping_runs[style] = [pingpong(style, args.round_trips, env)
                                   for _ in range(args.repeats)]
        ping[style] = statistics.median(runs)
        print(f'ping-pong {style:9s}: {ping[style]:7.0f} round trips/s '
              f'(median of {args.repeats}: {", ".join(f"{r:.0f}" for r in runs)})')
    start = time.monotonic()
    rates, ratios, memory, dropped, written, recorder_cpu, viewed, live_cpu, cold = sil_rate(
        args.steps, args.episodes, env, log_dir, args.cold_episodes)
    sil = statistics.median(rates['off'])
    # the ceilings drift by tens of percent within minutes here: measured again after the
    # episodes, and the ratios are over the median of the runs before and after them
    for style in ('waitset', 'spinner'):
        after = [pingpong(style, args.round_trips, env) for _ in range(args.repeats)]
        runs = ping_runs[style] + after
        ping[style] = statistics.median(runs)
        print(f'ping-pong {style:9s} after the episodes: '
              f'{", ".join(f"{r:.0f}" for r in after)}; median of all {len(runs)}: '
              f'{ping[style]:.0f} round trips/s')
    for mode, label in MODES:
        runs = rates[mode]
        print(f'{label}: {statistics.median(runs):7.0f} steps/s (median of {len(runs)} episodes '
              f'of {args.steps} steps: {", ".join(f"{r:.0f}" for r in runs)})')
    print(f'({time.monotonic() - start:.1f} s with start-up; episodes take turns: off, '
          + ', off, '.join(mode for mode, _ in MODES[1:]) + '; each ratio is a mode\'s episode '
          'over the one just before it)')
    print(f'ratio SIL / wait-set ping-pong: {sil / ping["waitset"]:.2f} (target >= 0.70)')
    print(f'ratio SIL / spinner ping-pong : {sil / ping["spinner"]:.2f} (target >= 0.6)')
    if cold['ratios']:
        print(f'SIL, episodes of {COLD_STEPS} steps back to back: '
              f'{statistics.median(cold["rates"]):7.0f} steps/s (median of the rounds\' medians '
              f'of {args.cold_episodes}); ratio to the long episode after them: '
              f'{statistics.median(cold["ratios"]):.2f} (rounds: '
              f'{", ".join(f"{r:.2f}" for r in cold["ratios"])}; target >= 0.85)')
    for mode, what in (('plant', 'in-process recorder (plant record_bag)'),
                       ('external', 'external recorder (ros2 run qc_bag record)')):
        ratio = statistics.median(ratios[mode])
        print(f'{what}: rate ratio {ratio:.3f} (median of the pairs), cost '
              f'{100 * (1 - ratio):.1f} % of the lock-step rate (target <= 10 %); dropped '
              f'{sum(dropped[mode])} messages (target 0; per episode {dropped[mode]}); wrote '
              f'{statistics.median(written[mode]) / 1024:.0f} KiB/s (median)'
              + (f'; recorder used {100 * statistics.median(recorder_cpu):.0f} % of a core'
                 if mode == 'external' else ''))
    ratio = statistics.median(ratios['live'])
    print(f'live view (ros2 run qc_live live, one Foxglove client on every channel): rate ratio '
          f'{ratio:.3f} (median of the pairs), cost {100 * (1 - ratio):.1f} % of the lock-step '
          'rate (target <= 10 %); '
          f'the client got {", ".join(f"{100 * v:.0f}" for v in viewed)} % of the states; '
          f'the live node used {100 * statistics.median(c[0] for c in live_cpu):.0f} % of a '
          f'core, the client {100 * statistics.median(c[1] for c in live_cpu):.0f} %')
    for i, sample in enumerate(memory):
        print(f'RSS after episode {i + 1}: '
              + ', '.join(f'{name} {mib:.1f} MiB' for name, mib in sample.items()))


if __name__ == '__main__':
    main()
