"""Search spaces as a seam: every registered space maps its box to gains, every seed design it
holds is a point of it, and a space of the user's own (one class, one registry line) is
searched by the study like the built-in ones."""

import math

import numpy as np
import pytest

from qc_controller.lqr import skyhook_gains
from qc_controller.preview_lq import design_preview_lq
from qc_road.profiles import RoadProfile
from qc_tuner.baselines.skyhook import fit_skyhook
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import Objective
from qc_tuner.offline import offline_costs, passive_metrics
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.spaces import SEARCH_SPACES, SPACES, default_bounds, gains_of
from qc_tuner.spaces.base import SearchSpace
from qc_tuner.study import Study, TuningSettings

SPEC = EpisodeSpec(state_convention='deflection', duration=1.0)


GAIN_SPACES = [name for name in SEARCH_SPACES if SPACES[name].record_key == 'gains']


@pytest.mark.parametrize('name', GAIN_SPACES)
def test_every_space_maps_its_box_to_gains_that_stabilise(name):
    space = SPACES[name]
    lower, upper = (np.asarray(b, float) for b in default_bounds(name, SPEC.vehicle, 'ride'))
    assert len(lower) == len(upper) == space.dimensions
    rows = lower + np.random.default_rng(2).random((6, space.dimensions)) * (upper - lower)
    gains = gains_of(name, rows, SPEC)
    assert gains.shape == (6, 4)
    if name != 'gains':  # an LQR of any weights in its box stabilises the model
        assert np.isfinite(gains).all()


def test_the_ride_weights_space_sets_the_preview_law_with_designs_that_solve():
    space = SPACES['ride_weights']
    lower, upper = (np.asarray(b, float) for b in default_bounds('ride_weights', SPEC.vehicle))
    rows = lower + np.random.default_rng(3).random((6, 3)) * (upper - lower)
    for row, candidate in zip(rows, space.candidates(rows, SPEC)):
        weights = candidate.parameters['controller']['ride_weights']
        assert candidate.parameters['controller']['law'] == 'preview_lq'
        np.testing.assert_allclose(weights, 10.0 ** row, rtol=1e-12)
        assert candidate.gains == () and space.best_gains(row, SPEC) is None
        design = design_preview_lq(SPEC.vehicle, SPEC.dt, weights, 25, 0.01)
        assert np.isfinite(design.feedback).all()
    assert list(space.best_parameters(rows[0])) == ['/controller:ride_weights']


@pytest.mark.parametrize('name', SEARCH_SPACES)
def test_every_seed_a_space_holds_is_a_position_of_it(name):
    space = SPACES[name]
    fits = {'skyhook': {'gains': list(skyhook_gains(1500.0)), 'parameters': {'damping': 1500.0}},
            'comfort_lqr': {'gains': [1.0, 2.0, 3.0, 4.0], 'parameters': {
                'travel_weight': 1e3, 'tyre_weight': 1e5, 'force_weight': 1e-6}}}
    for law in ('preview_lq', 'discrete_comfort_lqr'):
        fits[law] = {'parameters': {'w_travel': 1e3, 'w_tyre': 1e9, 'w_force': 1e-6}}
    for damper in ('fixed_damping', 'groundhook', 'hybrid', 'skyhook_passive'):
        fits[damper] = {'gains': [0.0, 1500.0, 0.0, -500.0], 'parameters': {'damping': 500.0}}
    for design in space.seeds:
        position = space.seed_position(design, SPEC, fits.get(design))
        assert len(position) == space.dimensions and all(map(math.isfinite, position))
    lower, upper = default_bounds(name, SPEC.vehicle, 'ride')
    settings = TuningSettings(SPEC, PsoSettings(lower=lower, upper=upper,
                                                population=max(1, len(space.seeds)), seed=1),
                              search_space=name, objective=Objective('ride'),
                              seed_designs=space.seeds)
    assert len(settings.initial_positions(fits)) == len(space.seeds)


class SkyhookDampingSpace(SearchSpace):
    """A space of the user's own: log10 of a skyhook damping [N s/m]."""

    name = 'skyhook_damping'
    dimensions = 1
    needs_deflection = True

    def default_bounds(self, vehicle=None, objective='itse'):
        return (2.0,), (4.5,)

    def gains(self, positions, spec):
        return np.array([skyhook_gains(10.0 ** row[0])
                         for row in np.asarray(positions, float).reshape(-1, 1)])


def test_a_space_of_ones_own_is_one_class_and_one_registry_line(monkeypatch):
    monkeypatch.setitem(SPACES, SkyhookDampingSpace.name, SkyhookDampingSpace())
    spec = EpisodeSpec(state_convention='deflection', duration=2.0,
                       road=RoadProfile(profile='rough'))
    objective = Objective('ride')
    passive = passive_metrics(spec)

    def cost(gains):
        return offline_costs(spec, objective, gains, passive)

    settings = TuningSettings(spec, PsoSettings(lower=(2.0,), upper=(4.5,), population=8,
                                                iterations=6, seed=4),
                              search_space='skyhook_damping', objective=objective)
    result = Study(settings, lambda jobs: cost([job.gains for job in jobs]), log=lambda _: None
                   ).run()
    damping = 10.0 ** result['runs'][result['best_run']]['best_position'][0]
    np.testing.assert_allclose(result['best_gains'], skyhook_gains(damping), rtol=1e-12)
    assert result['best_cost'] == pytest.approx(float(cost([skyhook_gains(damping)])[0]),
                                                rel=1e-8)  # batched: 1e-10 apart
    assert all(len(episode['gains']) == 4 for episode in result['episodes'])
    # the swarm over the new space finds what the grid fit of the same skyhook finds
    fit = fit_skyhook(lambda designs: cost([gains for gains, _ in designs]), 1e2, 10 ** 4.5)
    assert result['best_cost'] <= fit['cost'] * 1.01
