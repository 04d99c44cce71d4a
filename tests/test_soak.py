"""Soak: 1e6 lock-step steps in one episode (or 30 min, whichever first). The resident memory of
every node stays within 5 % of its value after warm-up, and open files and threads do not grow.
About 6 minutes here, so only with ``QC_SOAK=1`` (issue 6: "a flag, not in CI by default")."""

import os
import time

import pytest

from qc_client.sil_client import SilClient

STEPS = 1_000_000
WALL_LIMIT = 30 * 60.0  # [s]
WARM_UP = 30.0  # [s]

pytestmark = pytest.mark.skipif(os.environ.get('QC_SOAK') != '1',
                                reason='the soak runs 1e6 steps (minutes): set QC_SOAK=1')


def process_figures(pid):
    with open(f'/proc/{pid}/status') as f:
        status = dict(line.split(':', 1) for line in f if ':' in line)
    return {'rss_kib': int(status['VmRSS'].split()[0]), 'threads': int(status['Threads']),
            'open_files': len(os.listdir(f'/proc/{pid}/fd'))}


def test_a_million_steps_leave_memory_files_and_threads_flat(start_set, ros_node):
    sil_set = start_set(road={'profile': 'iso8608', 'start_time': 0.1},
                        controller={'gains': [291.6, 2918.8, -21633.0, -1884.8]},
                        plant={'autostart': False, 'duration': STEPS * 0.001})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(20.0)
    name = client.start_episode('soak')
    started = time.monotonic()
    samples = []
    while client.episode_finished(name) is None and time.monotonic() - started < WALL_LIMIT:
        spinner.spin_until(lambda: client.episode_finished(name) is not None, 5.0)
        samples.append((time.monotonic() - started,
                        {n.name: process_figures(n.process.pid) for n in sil_set.nodes}))
    if client.episode_finished(name) is None:
        client.stop_episode(name)
        spinner.spin_until(lambda: client.episode_finished(name) is not None, 10.0)
    status = client.episode_finished(name)
    print(f'soak: {status.outcome.value} after {status.steps} steps in {status.wall_time:.0f} s')
    warm = next(figures for t, figures in samples if t >= WARM_UP)
    last = samples[-1][1]
    for node_name, figures in last.items():
        print(f'  {node_name}: RSS {warm[node_name]["rss_kib"] / 1024:.1f} -> '
              f'{figures["rss_kib"] / 1024:.1f} MiB, threads {warm[node_name]["threads"]} -> '
              f'{figures["threads"]}, open files {warm[node_name]["open_files"]} -> '
              f'{figures["open_files"]}')
        assert figures['rss_kib'] <= 1.05 * warm[node_name]['rss_kib'], node_name
        assert figures['threads'] <= warm[node_name]['threads'], node_name
        assert figures['open_files'] <= warm[node_name]['open_files'], node_name
    assert status.steps == STEPS or time.monotonic() - started >= WALL_LIMIT
