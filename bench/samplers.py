"""Benchmark of the tuner's samplers at an equal episode budget, offline (the plant's own
numerics, the same to 1e-9 as over DDS), on the tuner's own problems.

    python bench/samplers.py              # 10 seeds per sampler (about 25 min here)
    python bench/samplers.py --quick      # 5 seeds, the ride problem at 16 x 12 (< 300 s)

Problems, each with the settings the tuner reads from the main job's parameters (the tuner's
parameter file plus ``qc_bringup.sil.TUNING``):

- ``itse``: ``./run.sh``'s tuning: ITSE of z1 - zr on the pot-hole, LQR weights on the
  deflection state, seeded with the plain LQR, peak force within the plain LQRs'; 12 x 15.
- ``ride``: ``./run.sh --tune ride``'s: Wk RMS / passive on three roads within 0.15 m of travel
  and a command within the actuator's 2 kN, the realistic car (2 kN, 10 ms lag, lift-off), the
  car-scaled gains box, seeded with the fitted skyhook, the fitted comfort LQR and the plain
  LQR; 16 x 49. Its earlier pipeline (PSO 16 x 4 then a refining swarm of 45 iterations) is a
  row of its own.
- ``tune``: a ``tune`` of two controller parameters, ``/controller:lqr_q_diag[0]`` and
  ``/controller:lqr_r`` (log), on ``itse``'s episode, started from the controller's defaults;
  K is the controller's own design from them (``qc_controller.lqr.lqr_gains``); 10 x 15.

For each problem and sampler: the median, min and max of the best cost at the budget over the
seeds; on how many seeds it comes within 1 % of the best cost any run found; the median number
of episodes it needed for that (over the seeds that got there). It writes the convergence plot
(median best cost over the best any run found, against episodes) to ``--plot``.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
import math
import os
import statistics
import sys
import time

import numpy as np

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')  # two worker processes on two cores
HERE = os.path.dirname(os.path.abspath(__file__))
WITHIN = 0.01


@dataclass(frozen=True)
class Contender:
    label: str
    sampler: str
    population: int = 0     # 0: the problem's
    refine: int = 0         # iterations of the refining swarm after the study (the old ride)


CONTENDERS = (Contender('pso', 'pso'), Contender('cmaes', 'cmaes'),
              Contender('cmaes/6', 'cmaes', 6), Contender('random', 'random'))
RIDE_TODAY = Contender('pso 16x4+45 (before)', 'pso', 16, 45)


def tuner_settings(parameters):
    """(TuningSettings, options) the tuner reads from its parameter file and ``parameters``."""
    import rclpy

    from qc_bringup.run_setup import config_dir
    from qc_client.processes import ros_args
    from qc_tuner.tuner_node import TunerNode

    rclpy.init(args=['tuner', *ros_args('', {'backend': 'offline', **parameters},
                                        [os.path.join(config_dir(), 'tuner.yaml')])])
    try:
        node = TunerNode()
        try:
            return node.settings()
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def problems(quick):
    """``{name: (TuningSettings, options, budget)}``."""
    from qc_bringup.sil import TUNING, _lqr_peak_force
    from qc_tuner.parameter_space import ParameterSpace
    from qc_tuner.study import TUNE

    short = {**TUNING['short'], 'force_limit': _lqr_peak_force()}
    itse, itse_options = tuner_settings(short)
    ride_parameters = {k: v for k, v in TUNING['ride'].items()
                       if k not in ('offline_first', 'pareto_points', 'refine_iterations')}
    ride, ride_options = tuner_settings(ride_parameters)
    space = ParameterSpace.parse(['/controller:lqr_q_diag[0]:1:1e8:log',
                                  '/controller:lqr_r:1e-10:1e-2:log']).with_base(
        {('controller', 'lqr_q_diag'): [1000.0] * 4, ('controller', 'lqr_r'): 1e-4})
    lower, upper = space.bounds()
    tune = replace(itse, search_space=TUNE, parameter_space=space, seed_designs=(),
                   seed_parameters=tuple(space.base_values()),
                   pso=replace(itse.pso, population=10, iterations=15, lower=tuple(lower),
                               upper=tuple(upper)))
    return {'itse': (itse, itse_options, 12 * 15),
            'ride': (ride, ride_options, 16 * (12 if quick else 49)),
            'tune': (tune, itse_options, 10 * 15)}


_CACHE = {}


def _problem_parts(name, settings, options):
    """(evaluate, fits) of a problem, made once per process."""
    if name not in _CACHE:
        from qc_tuner.backends import OfflineBackend
        from qc_tuner.offline import passive_metrics
        from qc_tuner.stages import fit_baselines

        specs = settings.road_specs()
        passive = {spec.label: passive_metrics(spec) for spec in specs}
        evaluate = OfflineBackend(specs, settings.objective, passive).evaluate
        if settings.parameter_space is not None:
            evaluate = _tuned_controller(settings, evaluate)
        fits = fit_baselines(settings, options, specs, passive, None, lambda _: None)
        _CACHE[name] = evaluate, fits
    return _CACHE[name]


def _tuned_controller(settings, evaluate):
    """``evaluate`` of a tune candidate: K is what qc_controller designs from its parameters."""
    from qc_controller.lqr import lqr_gains
    from qc_model.conventions import parse_convention
    from qc_tuner.study import Job

    convention = parse_convention(settings.episode.state_convention)

    def evaluate_parameters(jobs):
        gains = []
        for job in jobs:
            values = job.parameters['controller']
            gains.append(lqr_gains(settings.episode.vehicle, values['lqr_q_diag'],
                                   values['lqr_r'], convention))
        return evaluate([Job(job.name, tuple(k)) for job, k in zip(jobs, gains)])
    return evaluate_parameters


def run_one(task):
    """Best cost after each episode of one contender's run on one problem."""
    from qc_tuner.study import Study, refine

    name, settings, options, budget, contender, seed = task
    evaluate, fits = _problem_parts(name, settings, options)
    population = contender.population or settings.pso.population
    iterations = (budget // population - contender.refine) if contender.refine \
        else max(1, round(budget / population))
    searched = replace(settings, sampler=contender.sampler, pso=replace(
        settings.pso, seed=seed, population=population, iterations=iterations))
    study = Study(searched, evaluate, lambda _: None, fitted=fits)
    result = study.run()
    episodes = result['episodes']
    if contender.refine:
        episodes = episodes + refine(searched, evaluate, study, contender.refine,
                                     lambda _: None).result()['episodes']
    key = 'itse' if 'itse' in episodes[0] else 'cost'
    return np.minimum.accumulate([e[key] for e in episodes])


def summarise(name, curves, budget):
    """The table's lines for one problem: ``curves`` ``{label: [best after each episode]}``."""
    best_any = min(curve[-1] for runs in curves.values() for curve in runs)
    lines = [f'{name}: budget {budget} episodes, best cost any run found {best_any:.6g}',
             f'  {"sampler":22} {"median":>10} {"min":>10} {"max":>10} {"within 1 %":>11} '
             f'{"episodes to 1 % (median)":>25}']
    for label, runs in curves.items():
        finals = [curve[-1] for curve in runs]
        reached = [int(np.argmax(curve <= best_any * (1 + WITHIN))) + 1 for curve in runs
                   if curve[-1] <= best_any * (1 + WITHIN)]
        median = statistics.median(reached) if reached else math.nan
        lines.append(f'  {label:22} {statistics.median(finals):10.6g} {min(finals):10.6g} '
                     f'{max(finals):10.6g} {len(reached):>6d} / {len(runs):<3d} '
                     f'{median:25.0f}')
    return lines, best_any


def plot(path, results):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 4))
    for axis, (name, (curves, best_any)) in zip(np.atleast_1d(axes), results.items()):
        for label, runs in curves.items():
            length = min(len(curve) for curve in runs)
            excess = np.median([curve[:length] / best_any - 1.0 for curve in runs], axis=0)
            axis.plot(np.arange(1, length + 1), np.maximum(excess, 1e-5), label=label)
        axis.axhline(WITHIN, color='grey', linestyle=':', linewidth=1)
        axis.set(yscale='log', title=name, xlabel='episodes',
                 ylabel='median best cost / best any run found - 1')
        axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='5 seeds, a shorter ride budget')
    parser.add_argument('--seeds', type=int, default=0, help='seeds per sampler (default 10, '
                        'or 5 with --quick)')
    parser.add_argument('--plot', default='recordings/bench_samplers.png',
                        help='convergence plot (PNG)')
    args = parser.parse_args(argv)
    seeds = args.seeds or (5 if args.quick else 10)
    if seeds < 1:
        parser.error(f'--seeds {seeds} must be >= 1')
    os.makedirs(os.path.dirname(os.path.abspath(args.plot)), exist_ok=True)
    started = time.monotonic()
    table = problems(args.quick)
    results = {}
    with ProcessPoolExecutor(2) as pool:
        for name, (settings, options, budget) in table.items():
            contenders = CONTENDERS + ((RIDE_TODAY,) if name == 'ride' and not args.quick
                                       else ())
            tasks = [(name, settings, options, budget, contender, seed)
                     for contender in contenders for seed in range(1, seeds + 1)]
            t0 = time.monotonic()
            curves = {}
            for task, curve in zip(tasks, pool.map(run_one, tasks)):
                curves.setdefault(task[4].label, []).append(curve)
            lines, best_any = summarise(name, curves, budget)
            results[name] = (curves, best_any)
            print('\n'.join(lines))
            print(f'  ({len(tasks)} runs in {time.monotonic() - t0:.0f} s)', flush=True)
    plot(args.plot, results)
    print(f'convergence plot: {args.plot}; {time.monotonic() - started:.0f} s in all')
    return 0


if __name__ == '__main__':
    sys.exit(main())
