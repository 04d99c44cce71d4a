"""The tuner's study: the ask/tell loop over a sampler, held to a hand-driven sampler.

The PSO sampler must give, for the same seed, the identical result the paper's swarm gives when
driven by hand over the same costs: every position, cost and best, bit for bit. The other
samplers are held to their libraries (pycma, scipy's Sobol) driven by hand the same way.
"""

from dataclasses import replace
import math

import numpy as np
import pytest

from qc_model.vehicle import PRESETS
from qc_road.profiles import RoadProfile
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import Objective
from qc_tuner.offline import offline_costs, offline_itse, passive_metrics
from qc_tuner.samplers.pso import ParticleSwarm, PsoSettings
from qc_tuner.spaces import gains_of
from qc_tuner.spaces.gains import car_gain_bounds
from qc_tuner.study import Study, TuningSettings


def itse_evaluator(spec):
    return lambda jobs: offline_itse(spec, [job.gains for job in jobs])


def hand_driven_swarms(settings, cost_of_gains, initial=()):
    """Each run's swarm, driven by hand: ask, gains of the positions, their costs, tell."""
    swarms = []
    for run in range(settings.runs):
        swarm = ParticleSwarm(replace(settings.pso, seed=settings.pso.seed + run), initial)
        while not swarm.done:
            gains = gains_of(settings.search_space, swarm.ask(), settings.episode)
            costs = np.full(len(gains), np.inf)
            finite = np.isfinite(gains).all(axis=1)
            if finite.any():
                costs[finite] = cost_of_gains(gains[finite])
            swarm.tell(costs)
        swarms.append(swarm)
    return swarms


def assert_same_as_by_hand(result, swarms):
    best = min(swarms, key=lambda swarm: swarm.best_cost)
    assert result['best_cost'] == best.best_cost
    assert result['best_run'] == swarms.index(best)
    for run, swarm in zip(result['runs'], swarms):
        assert run['best_position'] == [float(v) for v in swarm.best_position]
        assert run['history'] == [float(c) for c in swarm.history]
    assert result['history'] == [float(c) for c in np.min([s.history for s in swarms], axis=0)]


@pytest.mark.parametrize('variant', ['gbest_iwm', 'inertia', 'constriction'])
def test_the_pso_study_is_the_hand_driven_swarm_bit_for_bit(variant):
    spec = EpisodeSpec(duration=1.0)
    settings = TuningSettings(spec, PsoSettings(population=5, iterations=4, variant=variant,
                                                seed=3), runs=2)
    result = Study(settings, itse_evaluator(spec), lambda _: None).run()
    swarms = hand_driven_swarms(settings, lambda gains: offline_itse(spec, gains))
    assert_same_as_by_hand(result, swarms)
    assert result['episodes_scored'] == 2 * 5 * 4


def test_the_pso_study_in_lqr_weights_is_the_hand_driven_swarm_bit_for_bit():
    spec = EpisodeSpec(duration=1.0, state_convention='deflection')
    settings = TuningSettings(spec, PsoSettings(population=4, iterations=3, seed=8,
                                                lower=(-2, -2, -2, -2, -10),
                                                upper=(8, 8, 8, 8, -2)),
                              search_space='lqr_weights', seed_designs=('lqr',))
    result = Study(settings, itse_evaluator(spec), lambda _: None).run()
    swarms = hand_driven_swarms(settings, lambda gains: offline_itse(spec, gains),
                                settings.initial_positions())
    assert_same_as_by_hand(result, swarms)


def test_the_pso_study_of_a_ride_tuning_is_the_hand_driven_swarm_bit_for_bit():
    vehicle = PRESETS['table1']
    spec = EpisodeSpec(vehicle=vehicle, road=RoadProfile('iso8608', iso_class='C', speed=20.0),
                       dt=0.004, duration=1.5, state_convention='deflection')
    objective = Objective('ride', travel_limit=0.1)
    settings = TuningSettings(spec, PsoSettings(population=6, iterations=3, seed=5,
                                                lower=car_gain_bounds(vehicle)[0],
                                                upper=car_gain_bounds(vehicle)[1]),
                              objective=objective, roads=('bump', 'iso8608'),
                              seed_designs=('passive',))
    passive = {s.road.profile: passive_metrics(s) for s in settings.road_specs()}

    def cost_of_gains(gains):
        return np.mean([offline_costs(s, objective, gains, passive[s.road.profile])
                        for s in settings.road_specs()], axis=0)
    result = Study(settings, lambda jobs: cost_of_gains([job.gains for job in jobs]),
                    lambda _: None).run()
    assert_same_as_by_hand(result, hand_driven_swarms(settings, cost_of_gains,
                                                      settings.initial_positions()))
    assert math.isfinite(result['best_cost'])
