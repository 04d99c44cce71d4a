"""Roads a tuning never saw: the same kinds as its own, other ones (ROS-free).

Each ISO 8608 road of the tuning is driven again with each validation seed (other phases, the
same class and speed); each deterministic road (pot-hole, bump, sine) at 0.8 and 1.2 times its
amplitude. A flat road and a recorded one have no other of their kind and are not validated.
The tuned gains and every baseline are measured on them, and the objective is compared there
without the limit penalties, each broken limit listed beside the figures
(``qc_tuner.comparison.compare``).
"""

from dataclasses import replace

from qc_model.ranges import NOISE_SEED_RANGE

__all__ = ['AMPLITUDE_FACTORS', 'DEFAULT_VALIDATION_SEEDS', 'check_validation_seeds',
           'validation_roads']

DEFAULT_VALIDATION_SEEDS = (9001, 9002, 9003, 9004)
"""Seeds no tuning of this project uses (its roads take seed 1 unless told otherwise)."""
AMPLITUDE_FACTORS = (0.8, 1.2)
_RANDOM, _SCALED = ('iso8608',), ('pothole', 'bump', 'rough')


def check_validation_seeds(seeds, tuning_seed: int) -> str:
    """'' if ``seeds`` can validate a tuning whose ISO 8608 roads take ``tuning_seed``, else
    why not (naming the value)."""
    seeds = list(seeds)
    low, high = NOISE_SEED_RANGE
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) or not low <= seed <= high:
            return (f'validation_seeds: {seed!r} is not allowed; each must be a whole number '
                    f'in [{low}, {high}]')
        if seed == tuning_seed:
            return (f'validation_seeds: {seed} is the seed the tuning\'s own ISO 8608 road '
                    f'takes (road.seed = {tuning_seed}): a validation road must be one the '
                    'tuning never saw')
    if len(set(seeds)) != len(seeds):
        return f'validation_seeds = {seeds} names a seed twice'
    return ''


def validation_roads(specs, seeds) -> dict:
    """``{label: EpisodeSpec}``: the validation roads of a tuning on ``specs`` (one per road
    and car), labelled ``<profile>_seed<seed>`` or ``<profile>_x<factor>`` (then ``@<car>``
    with several cars); empty without ``seeds``."""
    roads = {}
    if not seeds:
        return roads
    for spec in specs:
        road, car = spec.road, f'@{spec.car}' if spec.car else ''
        if road.profile in _RANDOM:
            for seed in seeds:
                roads[f'{road.profile}_seed{seed}{car}'] = replace(
                    spec, road=replace(road, seed=seed))
        elif road.profile in _SCALED:
            for factor in AMPLITUDE_FACTORS:
                roads[f'{road.profile}_x{factor:g}{car}'] = replace(
                    spec, road=replace(road, amplitude=road.amplitude * factor))
    return roads
