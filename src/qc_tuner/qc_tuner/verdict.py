"""How good the tuned gains are: every design measured on the training and validation roads,
and the comparison (ROS-free; episodes are run by callables).

``measure(name, spec, gains, state_convention)`` runs one episode and returns its metrics
(``objectives.episode_metrics``): over DDS on a worker, or offline with the offline backend.
"""

from qc_tuner.comparison import compare

__all__ = ['measure_designs', 'validate']


def measure_designs(designs: dict, roads: dict, measure, prefix: str) -> dict:
    """``{design: {label: metrics}}`` of ``designs`` (``{name: (gains, convention)}``) on
    ``roads`` (``{label: EpisodeSpec}``), road by road (one road change per road)."""
    measured = {name: {} for name in designs}
    for label, spec in roads.items():
        for name, (gains, convention) in designs.items():
            measured[name][label] = measure(f'{prefix}_{name}_{label}', spec, gains, convention)
    return measured


def validate(objective, tuned, baselines: dict, roads: dict, measure, passive: dict,
             eligible=None) -> dict:
    """The tuned gains ``(gains, convention)`` and the ``baselines`` (``{name: (gains,
    convention)}``) on the validation ``roads`` (``passive``: ``{label: the passive car's
    metrics}`` there): the result's ``validation``, with its ``comparison`` (the best
    baseline among ``eligible``, ``compare``)."""
    designs = {'tuned': tuned, **baselines}
    measured = measure_designs(designs, roads, measure, 'validation')
    tuned_metrics = measured.pop('tuned')
    return {'roads': {label: _road(spec) for label, spec in roads.items()},
            'metrics': {'tuned': tuned_metrics, **measured},
            'comparison': compare(objective, tuned_metrics, measured, passive,
                                  feasible_only=False, eligible=eligible)}


def _road(spec) -> dict:
    road = spec.road
    return {'profile': road.profile, 'amplitude': road.amplitude, 'seed': road.seed,
            'iso_class': road.iso_class, 'speed': road.speed}
