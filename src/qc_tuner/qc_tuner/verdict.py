"""How good the tuned gains are: the baselines fitted, every design measured on the training
and validation roads, and the comparison (ROS-free; episodes are run by callables).

``measure(name, spec, gains, state_convention)`` runs one episode and returns its metrics
(``objectives.episode_metrics``): over DDS on a worker, or offline with the offline backend.
``design_cost(designs)`` gives the tuning's cost (limits included, mean over the roads) of each
``(gains, state_convention)`` for the fits: offline where the offline backend models the car
(the same to 1e-9 as over DDS), else over DDS.
"""

from dataclasses import replace

import numpy as np

from qc_tuner.comparison import compare
from qc_tuner.offline import offline_costs, offline_episode_metrics

__all__ = ['measure_designs', 'offline_design_cost', 'passive_metrics',
           'validate']


def passive_metrics(spec) -> dict:
    """The passive car's metrics on ``spec``'s road and car (the ride objective's normaliser),
    computed offline: with no force the actuator, the sensors and the estimator change
    nothing, and a wheel that can lift off is modelled as the plant does, so the passive car
    scores exactly 1 on every road."""
    from qc_tuner.episode_spec import RealisticSettings

    car = RealisticSettings(spec.realistic.actuator)
    return offline_episode_metrics(replace(spec, realistic=car), [0.0] * 4)


def offline_design_cost(specs, objective, passive: dict):
    """``design_cost`` by the offline backend over ``specs`` (``passive``: ``{label:
    metrics}``)."""
    def design_cost(designs):
        costs = {spec.label: np.zeros(len(designs)) for spec in specs}
        for convention in {c for _, c in designs}:
            rows = [i for i, (_, c) in enumerate(designs) if c == convention]
            gains = [designs[i][0] for i in rows]
            for spec in specs:
                costs[spec.label][rows] = offline_costs(
                    replace(spec, state_convention=convention), objective, gains,
                    passive[spec.label])
        return objective.combined(costs)
    return design_cost


def measure_designs(designs: dict, roads: dict, measure, prefix: str) -> dict:
    """``{design: {label: metrics}}`` of ``designs`` (``{name: (gains, convention)}``) on
    ``roads`` (``{label: EpisodeSpec}``), road by road (one road change per road)."""
    measured = {name: {} for name in designs}
    for label, spec in roads.items():
        for name, (gains, convention) in designs.items():
            measured[name][label] = measure(f'{prefix}_{name}_{label}', spec, gains, convention)
    return measured


def validate(objective, tuned, baselines: dict, roads: dict, measure) -> dict:
    """The tuned gains ``(gains, convention)`` and the ``baselines`` (``{name: (gains,
    convention)}``) on the validation ``roads``: the result's ``validation``, with its
    ``comparison``."""
    designs = {'tuned': tuned, **baselines}
    measured = measure_designs(designs, roads, measure, 'validation')
    passive = {label: passive_metrics(spec) for label, spec in roads.items()}
    tuned_metrics = measured.pop('tuned')
    return {'roads': {label: _road(spec) for label, spec in roads.items()},
            'metrics': {'tuned': tuned_metrics, **measured},
            'comparison': compare(objective, tuned_metrics, measured, passive,
                                  feasible_only=False)}


def _road(spec) -> dict:
    road = spec.road
    return {'profile': road.profile, 'amplitude': road.amplitude, 'seed': road.seed,
            'iso_class': road.iso_class, 'speed': road.speed}
