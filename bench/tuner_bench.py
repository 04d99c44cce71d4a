"""Benchmark of the tuner: episodes/s offline and over the middleware with 1 and 2 workers, and
the wall time of the paper's protocol, measured in one run.

    python bench/tuner_bench.py                      # episodes/s (about 2 min)
    python bench/tuner_bench.py --paper-protocol     # + population 20 x 50 iterations, one run

(a) offline: ITSE of the default episode for one swarm (20 gains) and for the paper's 20 runs at
once (400), best of 3, in-process;
(b) middleware: ``ros2 run qc_tuner tuner`` on 1 and on 2 worker sets (three ``ros2 run``
processes each), population x iterations episodes; episodes/s from its per-iteration lines, and
each episode's wall time against the plant's own time for it (the tuner's overhead);
(c) variants: for the paper's budget (20 x 50), the ITSE each PSO variant reaches in the
Table 2 box (median of 5 seeds, offline), against the box optimum found by scipy's
differential evolution, as a ratio;
(d) the middleware's episodes/s against the bound the lock-step rate sets (steps/s of a long
episode on the same kind of set / steps per episode; target >= 0.75), beside what 750-step
episodes run back to back reach on that set with nothing read but their status (target >=
0.85), with each episode's ``episode_trajectory`` taken (how the tuner scores by default), and
with a client taking every state (what a tuner that scores from the ``state`` stream pays);
(e) the ride verdict: ``./run.sh --tune ride``'s tuning (the realistic actuator, fitted
baselines, offline-first search confirmed over DDS, validation roads, Pareto front) on one
worker set: each design's training and validation cost and the tuning's wall time (target
<= 6 min), and whether the tuned gains beat the best baseline there;
(f) with --paper-protocol: the paper's Table 2 protocol over the middleware (target <= 10 min),
its best ITSE against the offline backend's for the same gains, and how much the ITSE of the
best gains changes at dt = 1 ms. Resident memory of every process is sampled along the way.
"""

import argparse
import os
import re
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench import bench_environment, rss_mib  # noqa: E402


def offline_rate(batch: int, repeats: int = 3) -> float:
    from qc_tuner.episode_spec import EpisodeSpec
    from qc_tuner.offline import offline_itse
    from qc_tuner.spaces import default_bounds

    spec = EpisodeSpec()
    gains = np.random.default_rng(0).uniform(*default_bounds('gains'), (batch, 4))
    offline_itse(spec, gains[:2])  # imports and first-call costs out of the timing
    best = min(_timed(lambda: offline_itse(spec, gains)) for _ in range(repeats))
    return batch / best


def _timed(call) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


def variants_against_the_box_optimum(spec, seeds=5):
    """{variant: median best ITSE} for 20 x 50 in the Table 2 box, and the box optimum."""
    from scipy.optimize import differential_evolution

    from qc_tuner.offline import offline_itse
    from qc_tuner.samplers.pso import PAPER_LOWER, PAPER_UPPER, VARIANTS, ParticleSwarm, PsoSettings

    reached = {}
    for variant in VARIANTS:
        costs = []
        for seed in range(1, seeds + 1):
            swarm = ParticleSwarm(PsoSettings(20, 50, variant, seed=seed))
            while not swarm.done:
                swarm.tell(offline_itse(spec, swarm.ask()))
            costs.append(swarm.best_cost)
        reached[variant] = statistics.median(costs)
    optimum = differential_evolution(
        lambda x: offline_itse(spec, np.asarray(x).T), list(zip(PAPER_LOWER, PAPER_UPPER)),
        vectorized=True, seed=1, maxiter=300, popsize=30, tol=1e-10, polish=False)
    return reached, float(optimum.fun), int(optimum.nfev)


def lockstep_ceilings(env, log_dir, long_steps: int, episodes: int = 15) -> dict:
    """Episodes/s on one fresh set, as the plant times them: ``bound`` (steps/s of one long
    episode / states per tuning episode), ``alone`` (tuning episodes back to back, nothing read
    but their status), ``trajectory`` (the same with each episode's ``episode_trajectory``
    taken, as the tuner scores by default) and ``read`` (with a client taking every state, as a
    tuner scoring from the ``state`` stream must)."""
    import rclpy

    from qc_client.processes import SetProcesses
    from qc_client.sil_client import SilClient
    from qc_common.spin import make_hot_group, spinner_for
    from qc_tuner.episode_spec import EpisodeSpec

    spec = EpisodeSpec()
    plant = {'autostart': False, 'dt': spec.dt, 'duration': long_steps * spec.dt}
    with SetProcesses('/bench_rate', plant=plant, log_dir=log_dir, env=env):
        rclpy.init()
        node = rclpy.create_node('bench_rate')
        spinner = spinner_for(node, make_hot_group())
        try:
            client = SilClient(node, spinner, '/bench_rate', collect=False)
            client.wait_until_connected(30.0)
            client.run_episode('warm-up')
            status = client.run_episode('long').status
            ceilings = {'bound': status.steps / status.wall_time / (spec.steps + 1)}
            client.set_parameters('plant', {'duration': spec.duration})

            def back_to_back(driver, label):
                walls = [driver.run_episode(f'{label}_{i}').status.wall_time
                         for i in range(episodes)]
                return 1.0 / statistics.median(walls)

            ceilings['alone'] = back_to_back(client, 'alone')
            client.close()
            taker = SilClient(node, spinner, '/bench_rate', trajectory=True)
            taker.wait_until_connected(30.0)
            ceilings['trajectory'] = back_to_back(taker, 'trajectory')
            taker.close()
            reader = SilClient(node, spinner, '/bench_rate', forces=False)
            reader.wait_until_connected(30.0)
            ceilings['read'] = back_to_back(reader, 'read')
        finally:
            spinner.shutdown()
            node.destroy_node()
            rclpy.shutdown()
    return ceilings


def middleware_run(workers: int, params: dict, env, log_dir: str, label: str):
    """Run the tuner on ``workers`` fresh sets; return (episodes/s per iteration, wall time,
    plant episode wall times, RSS samples, result)."""
    from qc_client.processes import SetProcesses, ros_args, start_node
    from qc_tuner.results import read_result

    namespaces = [f'/bench{i}' for i in range(workers)]
    sets = [SetProcesses(ns, plant={'autostart': False}, log_dir=log_dir, env=env)
            for ns in namespaces]
    output = os.path.join(log_dir, f'{label}.yaml')
    tuner = start_node('qc_tuner', 'tuner',
                       ros_args('', {**params, 'workers': namespaces, 'output': output,
                                     'record_best': False}),
                       os.path.join(log_dir, f'{label}_tuner.log'), env, 'tuner')
    memory = []
    started = time.monotonic()
    try:
        while tuner.process.poll() is None:
            time.sleep(1.0)
            pids = {'tuner': tuner.process.pid, **{f'{s.namespace}/{n.name}': n.process.pid
                                                  for s in sets for n in s.nodes}}
            sample = {name: rss_mib(pid) for name, pid in pids.items()}
            if all(mib == mib for mib in sample.values()):  # NaN once a process has exited
                memory.append(sample)
        wall = time.monotonic() - started
        if tuner.process.returncode != 0:
            raise SystemExit(f'tuner failed: {tuner.log()[-2000:]}')
        log = tuner.log()
        rates = [float(m) for m in re.findall(r'\(([\d.]+) episodes/s\)', log)]
        plant_times = [float(t) for s in sets for n in s.nodes if n.name == 'plant'
                       for t in re.findall(r'finished: done after \d+ steps in ([\d.]+) s',
                                           n.log())]
        return rates, wall, plant_times, memory, read_result(output)
    finally:
        tuner.stop()
        for s in sets:
            s.stop()


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--population', type=int, default=10)
    parser.add_argument('--iterations', type=int, default=3)
    parser.add_argument('--paper-protocol', action='store_true',
                        help='also run population 20 x 50 iterations over the middleware')
    parser.add_argument('--paper-workers', type=int, default=2,
                        help='worker sets for the paper protocol (default 2)')
    args = parser.parse_args()

    log_dir, env = bench_environment('qc_tuner_bench_', '43')
    from qc_tuner.episode_spec import EpisodeSpec

    spec = EpisodeSpec()
    print(f'machine: {os.cpu_count()} cores; default episode: {spec.steps} steps of dt '
          f'{spec.dt} s ({spec.duration} s, {spec.road.profile} {spec.road.amplitude} m); '
          f'logs {log_dir}')
    offline = {batch: offline_rate(batch) for batch in (20, 400)}
    for batch, rate in offline.items():
        print(f'offline, {batch:3d} episodes at once: {rate:8.0f} episodes/s (best of 3)')
    small = {'population': args.population, 'iterations': args.iterations}
    per_worker, per_worker_median = {}, {}
    for workers in (1, 2):
        rates, wall, plant_times, memory, _ = middleware_run(workers, small, env, log_dir,
                                                             f'w{workers}')
        episodes = args.population * args.iterations
        per_worker[workers] = episodes / wall
        per_worker_median[workers] = statistics.median(rates)
        print(f'middleware, {workers} worker(s): {statistics.median(rates):6.2f} episodes/s '
              f'(median of {len(rates)} iterations: {", ".join(f"{r:.2f}" for r in rates)}); '
              f'{episodes} episodes in {wall:.1f} s with start-up; plant time per episode '
              f'{statistics.median(plant_times):.3f} s (median)')
        print('  RSS at the end: ' + ', '.join(f'{n} {m:.0f} MiB' for n, m in memory[-1].items()))
    print(f'ratio 2 workers / 1 worker: {per_worker[2] / per_worker[1]:.2f}')
    ceilings = lockstep_ceilings(env, log_dir, 7500)
    bound = ceilings['bound']
    tuner = per_worker_median[1]
    print(f'bound the lock-step rate sets: {bound:.2f} episodes/s of {spec.steps + 1} states '
          f'({bound * (spec.steps + 1):.0f} steps/s in one long episode)')
    print(f'  back-to-back episodes, only their status read: {ceilings["alone"]:.2f} '
          f'episodes/s = {ceilings["alone"] / bound:.2f} of the bound')
    print(f'  the same, each episode_trajectory taken: {ceilings["trajectory"]:.2f} '
          f'episodes/s = {ceilings["trajectory"] / bound:.2f} of the bound')
    print(f'  the same, every state taken by a client: {ceilings["read"]:.2f} episodes/s = '
          f'{ceilings["read"] / bound:.2f} of the bound')
    print(f'  the tuner, 1 worker: {tuner:.2f} episodes/s = {tuner / bound:.2f} of the bound '
          f'(target >= 0.75) = {tuner / ceilings["trajectory"]:.2f} of the trajectory-taking '
          'ceiling')
    reached, optimum, evaluations = variants_against_the_box_optimum(spec)
    print(f'box optimum (differential evolution, {evaluations} vectorised calls, offline): ITSE '
          f'{optimum:.6g}')
    for variant, cost in reached.items():
        print(f'  {variant:12s} 20 x 50, median of 5 seeds: ITSE {cost:.6g} = '
              f'{cost / optimum:.3f} x the box optimum')
    print(f'ratio offline (400 at once) / middleware (1 worker): '
          f'{offline[400] / per_worker[1]:.0f}')
    ride(env, log_dir)
    if args.paper_protocol:
        paper(args.paper_workers, env, log_dir, spec)


def ride(env, log_dir):
    from qc_bringup.sil import TUNING

    _, wall, _, memory, result = middleware_run(1, TUNING['ride'], env, log_dir, 'ride')
    comparison = result['comparison']
    training = comparison.get('training', comparison)
    print(f"ride tuning (--tune ride, 1 worker, {result['settings']['plant']}): "
          f"{result['tuning_wall_time']:.0f} s tuning and validation ({wall:.0f} s with "
          'start-up; target <= 360 s)')
    print(f"  {'design':15s} {'training':>9s} {comparison.get('on', 'training'):>11s}  "
          'limits broken there')
    for name, cost in comparison['cost'].items():
        broken = ', '.join(comparison['broken_limits'].get(name, [])) or 'none'
        print(f"  {name:15s} {training['cost'][name]:9.4f} {cost:11.4f}  {broken}")
    best = comparison['best_baseline']
    print(f"  tuned against the best baseline ({best}): "
          f"{comparison['vs_best_baseline_percent']:+.1f} % on {comparison.get('on')} roads "
          f"(ratio {comparison['cost']['tuned'] / comparison['cost'][best]:.3f}, target <= 1.02);"
          f" {training['vs_best_baseline_percent']:+.1f} % against {training['best_baseline']} "
          'on the training roads')
    print('  RSS at the end: ' + ', '.join(f'{n} {m:.0f} MiB' for n, m in memory[-1].items()))


def paper(workers, env, log_dir, spec):
    from dataclasses import replace

    from qc_tuner.offline import offline_itse

    rates, wall, _, memory, result = middleware_run(
        workers, {'population': 20, 'iterations': 50}, env, log_dir, 'paper')
    gains = [result['best_gains']]
    offline = offline_itse(spec, gains)[0]
    fine = offline_itse(replace(spec, dt=0.001), gains)[0]
    print(f'paper protocol (20 x 50, one run, {workers} worker(s)): {wall:.0f} s '
          f'({wall / 60:.1f} min, target <= 10 min), {statistics.median(rates):.2f} episodes/s')
    print(f'  best ITSE {result["best_itse"]:.9g} with K = '
          f'[{", ".join(f"{k:.6g}" for k in result["best_gains"])}]; offline backend, same '
          f'gains: {offline:.9g} (relative difference '
          f'{abs(offline / result["best_itse"] - 1):.1e})')
    change = 100 * (result['best_itse'] / fine - 1)
    print(f'  the same gains at dt = 1 ms: ITSE {fine:.9g} ({change:+.2f} % at dt = {spec.dt} s)')
    first, last = memory[0], memory[-1]
    print('  RSS first / last sample: ' + ', '.join(
        f'{name} {first[name]:.0f}/{last[name]:.0f} MiB' for name in first))


if __name__ == '__main__':
    main()
