"""How much look-ahead is worth: the preview LQ (``law: preview_lq``) on ``./run.sh --tune
ride``'s realistic car (2 kN, 10 ms lag, a wheel that can lift off; its three training roads,
0.15 m of travel, the command within 2 kN), its ``ride_weights`` fitted at each look-ahead by
CMA-ES (pycma, log10 box, on the training roads, the tuning's own cost with its limits), then
judged on the validation roads neither saw: mean Wk RMS over the passive car's, peak travel and
peak command. Beside it, in the same run, the designs an engineer fits without look-ahead (the
tuner's fitted skyhook and comfort LQR, on the same roads and limits), and the MPC (``law:
mpc``, OSQP) with the preview LQ's fitted weights at each look-ahead (its horizon the look-ahead,
50 steps without one; within 0.15 m of travel and the 2 kN command, no lift-off planned), run
step by step in the loop of the plant's exact step. Offline: the plant's own numerics, the same
to 1e-9 as over DDS (``tests/test_preview_dds.py``).

    python bench/preview_horizon.py [--quick] [--plot docs/preview_horizon.png]
"""

import argparse
from dataclasses import replace
import os
import sys
import time

import numpy as np

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
HERE = os.path.dirname(os.path.abspath(__file__))
LOOKAHEADS = (0.0, 0.05, 0.1, 0.2, 0.4)  # [s]
LOWER, UPPER = np.array([1.0, 2.0, -9.0]), np.array([6.0, 7.0, -4.0])  # log10 ride_weights
START = np.array([3.0, 4.0, -6.0])


def designs(settings, spec, logs, steps):
    from qc_controller.preview_lq import design_preview_lq

    lag = spec.realistic.actuator.actuator_time_constant
    out = []
    for row in np.atleast_2d(logs):
        try:
            out.append(design_preview_lq(spec.vehicle, spec.dt, 10.0 ** row, steps, lag))
        except ValueError:
            out.append(None)
    return out


def costs(settings, specs, passive, logs, steps):
    """The tuning's cost (limits included, mean over the roads) of each row of ``logs``."""
    from qc_tuner.linear_law import LinearLaw
    from qc_tuner.offline import law_metrics

    per_road = []
    for spec in specs:
        made = designs(settings, spec, logs, steps)
        cost = np.full(len(made), np.inf)
        solved = [i for i, design in enumerate(made) if design is not None]
        if solved:
            metrics = law_metrics(spec, LinearLaw.of_preview(spec, [made[i] for i in solved]))
            cost[solved] = settings.objective.cost(metrics, passive[spec.label])
        per_road.append(cost)
    return np.mean(per_road, axis=0)


def fit(settings, specs, passive, steps, evaluations):
    """The log10 ride_weights of the lowest cost CMA-ES finds within ``evaluations``."""
    import cma

    span = (UPPER - LOWER)
    options = {'bounds': [[0.0] * 3, [1.0] * 3], 'popsize': 8, 'seed': 5, 'verbose': -9,
               'maxfevals': evaluations}
    strategy = cma.CMAEvolutionStrategy(list((START - LOWER) / span), 0.25, options)
    best = (np.inf, START)
    while not strategy.stop():
        unit = strategy.ask()
        logs = LOWER + np.array(unit) * span
        cost = costs(settings, specs, passive, logs, steps)
        strategy.tell(unit, [c if np.isfinite(c) else 1e9 for c in cost])
        i = int(np.argmin(cost))
        if cost[i] < best[0]:
            best = (float(cost[i]), logs[i])
    return best


def judged(specs, made_for):
    """(mean Wk RMS / passive, peak travel [m], peak command [N]) over ``specs``; ``made_for(
    spec)`` gives the ``LinearLaw`` of one design on that road."""
    from qc_tuner.offline import law_metrics, passive_metrics

    ratios, travel, force = [], [], []
    for spec in specs:
        metrics = law_metrics(spec, made_for(spec))
        ratios.append(metrics['wk_rms'][0] / passive_metrics(spec)['wk_rms'])
        travel.append(metrics['travel_peak'][0])
        force.append(metrics['force_peak'][0])
    return float(np.mean(ratios)), float(np.max(travel)), float(np.max(force))


def mpc_judged(specs, weights, steps):
    """``judged`` of the MPC of ``weights`` seeing ``steps`` ahead, each road run step by step
    through the plant's exact step (the MPC is no linear law: no vectorised episodes)."""
    from qc_controller.mpc import MpcLaw, MpcLimits
    from qc_model.exact_step import ExactStep
    from qc_model.model import quarter_car
    from qc_tuner.objectives import episode_metrics
    from qc_tuner.offline import passive_metrics

    ratios, travel, force = [], [], []
    for spec in specs:
        car, options = spec.vehicle, spec.realistic.actuator
        law = MpcLaw(car, spec.dt, weights, steps or 50, steps, options.actuator_time_constant,
                     MpcLimits(options.force_limit, 0.15, options.tire_lift_off))
        n = round(spec.duration / spec.dt)
        times = np.arange(n + 1 + steps) * spec.dt
        heights, rates = spec.road.sample(times)
        stepper = ExactStep(quarter_car(car), car, spec.dt, options)
        x, applied, states, forces = np.zeros(4), 0.0, [], []
        for k in range(n + 1):
            u = law.force(x, heights[k], heights[k + 1:k + 1 + steps], applied)
            states.append(x)
            forces.append(u)
            if k < n:
                result = stepper.step(x, applied, u, heights[k], heights[k + 1])
                x, applied = result.state, result.applied_force
        s = np.array(states)
        metrics = episode_metrics(car, spec.itse_signal, times[:n + 1],
                                  np.stack([s[:, 0], s[:, 2], heights[:n + 1]], axis=1),
                                  np.stack([s[:, 1], s[:, 3], rates[:n + 1]], axis=1),
                                  np.array(forces), options)
        ratios.append(metrics['wk_rms'] / passive_metrics(spec)['wk_rms'])
        travel.append(metrics['travel_peak'])
        force.append(metrics['force_peak'])
    return float(np.mean(ratios)), float(np.max(travel)), float(np.max(force))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true',
                        help='fewer fits (about 40 s; the full run about 2 min)')
    parser.add_argument('--plot', default='', help='PNG of ride against look-ahead')
    args = parser.parse_args()
    sys.path.insert(0, HERE)
    from samplers import tuner_settings

    from qc_bringup.sil import TUNING
    from qc_tuner.baselines import baseline_designs
    from qc_tuner.linear_law import LinearLaw
    from qc_tuner.offline import passive_metrics
    from qc_tuner.stages import fit_baselines
    from qc_tuner.validation import validation_roads

    parameters = {k: v for k, v in TUNING['ride'].items()
                  if k not in ('offline_first', 'pareto_points', 'refine_iterations')}
    settings, options = tuner_settings(parameters)
    specs = settings.road_specs()
    passive = {spec.label: passive_metrics(spec) for spec in specs}
    roads = validation_roads(specs, [9001, 9002, 9003, 9004])
    validation = list(roads.values())
    started = time.monotonic()
    fits = fit_baselines(settings, options, specs, passive, None, lambda _: None)
    rows = []
    for name, (gains, convention) in baseline_designs(settings.episode.vehicle, fits).items():
        if name in ('skyhook', 'comfort_lqr'):
            rows.append((f'{name} (fitted, no look-ahead)', None, judged(
                validation, lambda spec, g=gains, c=convention: LinearLaw.of_gains(
                    replace(spec, state_convention=c), [g]))))
    evaluations = 48 if args.quick else 160
    lookaheads = (0.0, 0.1, 0.2) if args.quick else LOOKAHEADS
    for lookahead in lookaheads:
        steps = round(lookahead / settings.episode.dt)
        cost, logs = fit(settings, specs, passive, steps, evaluations)
        weights = 10.0 ** logs
        row = judged(validation, lambda spec, logs=logs, steps=steps: LinearLaw.of_preview(
            spec, designs(settings, spec, logs, steps)))
        rows.append((f'preview_lq {lookahead:g} s ({steps} samples)', weights, row))
        print(f'{rows[-1][0]}: training cost {cost:.4f}, ride_weights '
              f'{[float(f"{w:.3g}") for w in weights]}; {time.monotonic() - started:.0f} s',
              flush=True)
        rows.append((f'mpc {lookahead:g} s (horizon {steps or 50})', weights,
                     mpc_judged(validation, weights, steps)))
        print(f'{rows[-1][0]}: validation {rows[-1][2][0]:.3f} x passive, peak travel '
              f'{rows[-1][2][1]:.3f} m; {time.monotonic() - started:.0f} s', flush=True)
    report(rows, args.plot)
    print(f'{time.monotonic() - started:.0f} s in all; validation roads: '
          f'{", ".join(roads)}')


def report(rows, plot):
    best_blind = min(row[2][0] for row in rows
                     if '(fitted' in row[0] or row[0].startswith('preview_lq 0 s '))
    print('\n| design | ride_weights | validation Wk RMS / passive | vs best without look-ahead '
          '| peak travel [m] | peak command [N] |\n|---|---|---|---|---|---|')
    for name, weights, (ride, travel, force) in rows:
        shown = '' if weights is None else ', '.join(f'{w:.3g}' for w in weights)
        print(f'| {name} | {shown} | {ride:.3f} | {100 * (ride / best_blind - 1):+.1f} % | '
              f'{travel:.3f} | {force:.0f} |')
    if plot:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt

        preview = [(float(name.split()[1]), ride) for name, _, (ride, _, _) in rows
                   if name.startswith('preview_lq')]
        figure, axis = plt.subplots(figsize=(6, 4))
        mpc = [(float(name.split()[1]), ride) for name, _, (ride, _, _) in rows
               if name.startswith('mpc')]
        axis.plot(*zip(*preview), 'o-', label='preview_lq, weights fitted at each')
        axis.plot(*zip(*mpc), 's--', label='mpc, the same weights, within 0.15 m')
        for name, _, (ride, _, _) in rows:
            if '(fitted' in name:
                axis.axhline(ride, linestyle='--', color='grey')
                axis.annotate(name.split()[0], (0.0, ride), fontsize='small')
        axis.set_xlabel('look-ahead [s]')
        axis.set_ylabel('validation Wk RMS / passive')
        axis.set_title('the realistic car on roads the fits never saw')
        axis.grid(True, alpha=0.3)
        axis.legend(loc='best', fontsize='small')
        figure.tight_layout()
        figure.savefig(plot, dpi=90)
        print(f'picture in {plot}')


if __name__ == '__main__':
    main()
