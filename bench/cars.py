"""Tuned for one car or for the range: ``./run.sh --tune ride``'s tuning (realistic car, three
roads, 0.15 m of travel, the car-scaled gains box, seeded with the fitted skyhook, comfort LQR
and plain LQR; PSO 16 x 4 then 45 refining iterations), offline (the plant's own numerics,
the same to 1e-9 as over DDS), once on the nominal car and once with ``cars`` (a light, the
nominal and a laden body, the laden one with an aged 1.5 kN actuator) and ``car_cost: worst``.
Each tuned design and each tuning's fitted comfort LQR is then judged on every car on the
validation roads (roads neither tuning saw): mean Wk RMS over the passive car's, peak travel.

    python bench/cars.py              # about 5 min here
"""

from dataclasses import replace
import os
import sys
import time

import numpy as np

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
HERE = os.path.dirname(os.path.abspath(__file__))
CARS = ('sprung_mass=240.0', 'sprung_mass=300.0', 'sprung_mass=420.0,force_limit=1500.0')
NAMES = ('light 240 kg', 'nominal 300 kg', 'laden 420 kg, 1.5 kN')


def tuned(settings, options, log):
    """(best gains, fits) of the ride tuning on ``settings``, as the tuner runs it offline."""
    from qc_tuner.backends import OfflineBackend
    from qc_tuner.offline import passive_metrics
    from qc_tuner.stages import fit_baselines
    from qc_tuner.study import Study, refine

    specs = settings.road_specs()
    passive = {spec.label: passive_metrics(spec) for spec in specs}
    evaluate = OfflineBackend(specs, settings.objective, passive).evaluate
    fits = fit_baselines(settings, options, specs, passive, None, log)
    study = Study(settings, evaluate, log=lambda _: None, fitted=fits)
    first = study.run()
    second = refine(settings, evaluate, study, 45, lambda _: None).result()
    best = min((first, second), key=lambda result: result['best_cost'])
    log(f'  best cost {best["best_cost"]:.4f}')
    return best['best_gains'], fits


def judged(settings, designs):
    """``{design: [(mean Wk RMS / passive on the validation roads, peak travel [m] there,
    peak travel on the training roads) per car]}``."""
    from qc_tuner.offline import offline_episode_metrics, passive_metrics
    from qc_tuner.validation import validation_roads

    out = {name: [] for name in designs}
    for car in settings.car_specs():
        training = [replace(car, road=replace(car.road, profile=profile))
                    for profile in settings.roads]
        roads = validation_roads(training, [9001, 9002, 9003, 9004])
        for name, gains in designs.items():
            ratios, travel = [], []
            for spec in roads.values():
                metrics = offline_episode_metrics(spec, gains)
                ratios.append(metrics['wk_rms'] / passive_metrics(spec)['wk_rms'])
                travel.append(metrics['travel_peak'])
            trained = max(offline_episode_metrics(spec, gains)['travel_peak']
                          for spec in training)
            out[name].append((float(np.mean(ratios)), float(np.max(travel)), trained))
    return out


def main():
    sys.path.insert(0, HERE)
    from samplers import tuner_settings

    from qc_bringup.sil import TUNING
    from qc_tuner.cars import parse_car

    parameters = {k: v for k, v in TUNING['ride'].items()
                  if k not in ('offline_first', 'pareto_points', 'refine_iterations')}
    nominal, options = tuner_settings(parameters)
    cars = tuple(parse_car(text) for text in CARS)
    ranged = replace(nominal, cars=cars, objective=replace(nominal.objective, car_cost='worst'))
    started = time.monotonic()
    print('tuning on the nominal car ...', flush=True)
    nominal_gains, nominal_fits = tuned(nominal, options, print)
    print(f'tuning on the three cars (car_cost worst) ... ({time.monotonic() - started:.0f} s)',
          flush=True)
    ranged_gains, ranged_fits = tuned(ranged, options, print)
    designs = {'tuned on the nominal car': nominal_gains,
               'tuned on the range (worst)': ranged_gains,
               'comfort LQR fitted on the nominal car': nominal_fits['comfort_lqr']['gains'],
               'comfort LQR fitted on the range': ranged_fits['comfort_lqr']['gains']}
    table = judged(ranged, designs)
    limit = nominal.objective.travel_limit
    print(f'\n({time.monotonic() - started:.0f} s in all) peak travel on the training roads '
          f'(pot-hole, bump, ISO 8608 C), limit {limit} m:')
    print(f'{"design":40s}' + ''.join(f'{name:>24s}' for name in NAMES))
    for name, rows in table.items():
        print(f'{name:40s}' + ''.join(f'{trained:22.4f} {"!" if trained > limit else " "}'
                                      for _, _, trained in rows))
    print('\nWk RMS over the passive car\'s on the validation roads (ISO 8608 seeds 9001-9004, '
          'pot-hole and bump x 0.8, x 1.2), mean; their peak travel:')
    print(f'{"design":40s}' + ''.join(f'{name:>24s}' for name in NAMES) + f'{"worst car":>12s}')
    for name, rows in table.items():
        cells = ''.join(f'{ratio:14.3f} x {travel:.3f} m' for ratio, travel, _ in rows)
        print(f'{name:40s}{cells}{max(r for r, _, _ in rows):10.3f} x')
    print('(! breaks the travel limit; on the validation roads a pot-hole 1.2 times as deep takes '
          'every design past it)')


if __name__ == '__main__':
    main()
