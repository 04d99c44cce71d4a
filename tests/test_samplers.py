"""The tuner's samplers (ROS-free): each held to its library driven by hand (pycma, scipy's
Sobol), to the problems it must solve, and to an exact resume through the study's checkpoint."""

from dataclasses import replace
import math

import cma
import numpy as np
import pytest
from scipy.stats import qmc

from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.offline import offline_itse
from qc_tuner.samplers import SAMPLERS, sampler_class
from qc_tuner.samplers.cmaes import CENTRE_STEP, DESIGN_STEP
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.study import Study, TuningSettings

BOX = PsoSettings(population=8, iterations=40, lower=(-3.0, -1.0, 0.0), upper=(5.0, 4.0, 2.0),
                  seed=4)


def sphere_about(centre):
    return lambda points: np.sum((np.asarray(points) - centre) ** 2, axis=1)


def minimise(sampler, cost):
    while not sampler.done:
        sampler.tell(cost(sampler.ask()))
    return sampler


def test_cmaes_is_pycma_driven_by_hand_in_the_unit_box():
    lower, upper = np.array(BOX.lower), np.array(BOX.upper)
    cost = sphere_about(np.array([1.0, 2.0, 0.5]))
    ours = sampler_class('cmaes')(replace(BOX, iterations=6))
    rng = np.random.default_rng(BOX.seed)
    es = cma.CMAEvolutionStrategy([0.5] * 3, CENTRE_STEP, {
        'bounds': [0, 1], 'popsize': 8, 'seed': np.nan, 'verbose': -9, 'verb_log': 0,
        'randn': lambda count, size: rng.standard_normal((count, size))})
    for _ in range(6):
        unit = np.array(es.ask())
        points = ours.ask()
        np.testing.assert_allclose(points, lower + unit * (upper - lower), rtol=0, atol=1e-12)
        costs = cost(points)
        ours.tell(costs)
        es.tell(list(unit), list(costs))
    assert ours.best_cost == pytest.approx(min(es.result.fbest, ours.best_cost))


def test_cmaes_starts_at_the_first_design_and_evaluates_every_design_first():
    designs = [[4.0, 3.0, 1.5], [-2.0, 0.0, 0.2]]
    sampler = sampler_class('cmaes')(BOX, designs)
    first = sampler.ask()
    np.testing.assert_allclose(first[:2], designs, atol=1e-12)
    sampler.tell(sphere_about(np.array(designs[0]))(first))
    # the other points were drawn around the first design with the small step, not the centre
    spread = np.abs(first[2:] - designs[0]) / (np.array(BOX.upper) - np.array(BOX.lower))
    assert np.median(spread) < 3 * DESIGN_STEP


@pytest.mark.parametrize('name', sorted(SAMPLERS))
def test_every_sampler_beats_its_start_on_a_sphere_and_keeps_to_the_box(name):
    centre = np.array([1.0, 2.0, 0.5])
    sampler = minimise(sampler_class(name)(BOX), sphere_about(centre))
    assert sampler.evaluations == 8 * 40 and len(sampler.history) == 40
    assert all(b <= a for a, b in zip(sampler.history, sampler.history[1:]))
    tolerance = {'pso': 1e-3, 'cmaes': 1e-6, 'random': 0.3}[name]
    assert sampler.best_cost < tolerance
    positions, costs = sampler.elite
    assert len(positions) == 8 and costs.min() == sampler.best_cost
    assert (positions >= np.array(BOX.lower)).all() and (positions <= np.array(BOX.upper)).all()


def test_random_is_scipys_scrambled_sobol_over_the_box_with_the_designs_first():
    sampler = sampler_class('random')(replace(BOX, iterations=3), [[0.0, 0.0, 1.0]])
    engine = qmc.Sobol(3, scramble=True, seed=np.random.default_rng(BOX.seed))
    with pytest.warns(UserWarning):
        expected = qmc.scale(engine.random(24), BOX.lower, BOX.upper)
    seen = []
    while not sampler.done:
        seen.append(sampler.ask())
        sampler.tell(np.zeros(8))
    seen = np.concatenate(seen)
    np.testing.assert_allclose(seen[0], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(seen[1:], expected[1:], rtol=0, atol=1e-12)


def test_cmaes_ranks_a_diverged_candidate_after_every_finite_one_and_restarts_from_its_best():
    lower = np.array(BOX.lower)
    finite_region = sphere_about(np.array([1.0, 2.0, 0.5]))

    def cost(points):  # half the box diverges
        costs = finite_region(points)
        return np.where(points[:, 0] > 3.0, np.inf, costs)
    sampler = minimise(sampler_class('cmaes')(replace(BOX, iterations=120)), cost)
    assert sampler.best_cost < 1e-6 and math.isfinite(sampler.best_cost)
    assert sampler.best_position[0] <= 3.0 and (sampler.best_position >= lower).all()
    assert sampler.restarts >= 1  # converged before the budget was spent, then started again


def test_cmaes_needs_two_candidates_per_generation():
    assert 'population >= 2' in sampler_class('cmaes').problem(replace(BOX, population=1))
    with pytest.raises(ValueError, match='population >= 2'):
        TuningSettings(EpisodeSpec(), PsoSettings(population=1, seed=1), sampler='cmaes')
    with pytest.raises(ValueError, match="sampler = 'tpe' is not allowed; allowed: 'pso'"):
        TuningSettings(EpisodeSpec(), PsoSettings(seed=1), sampler='tpe')


@pytest.mark.parametrize('name', sorted(SAMPLERS))
def test_a_resumed_study_of_every_sampler_gives_the_identical_result(tmp_path, name):
    spec = EpisodeSpec(duration=1.0)
    settings = TuningSettings(spec, PsoSettings(population=5, iterations=4, seed=9), runs=2,
                              sampler=name, seed_designs=('passive',))

    def evaluate(jobs, calls=None):
        if calls is not None:
            calls.extend(jobs)
        return offline_itse(spec, [job.gains for job in jobs])
    whole = Study(settings, evaluate, lambda _: None).run()
    checkpoint = str(tmp_path / 'study.json')
    interrupted = Study(settings, evaluate, lambda _: None, checkpoint)
    interrupted.step()
    interrupted.step()
    calls = []
    resumed = Study.resume(checkpoint, settings, lambda jobs: evaluate(jobs, calls),
                           lambda _: None)
    result = resumed.run()
    assert len(calls) == 2 * 2 * 5
    for key in ('best_gains', 'best_cost', 'history', 'runs', 'episodes', 'sampler'):
        assert result[key] == whole[key], key
    assert whole['sampler'] == name and whole['settings']['sampler'] == name
    with pytest.raises(ValueError, match='sampler'):  # a checkpoint of another sampler
        other = 'random' if name != 'random' else 'pso'
        Study.resume(checkpoint, replace(settings, sampler=other), evaluate)


@pytest.mark.parametrize('name', ['cmaes', 'random'])
def test_an_edited_replay_state_is_refused_naming_what_is_wrong(name):
    sampler = sampler_class(name)(BOX)
    sampler.tell(np.ones(8))
    state = sampler.state_dict()
    for edit, message in ((lambda s: s['told'][0].pop(), 'expected 8 costs'),
                          (lambda s: s['told'][0].__setitem__(0, 'x'), 'could not convert'),
                          (lambda s: s['told'].extend([[1.0] * 8] * 40), 'more than the 40'),
                          (lambda s: s['told'][0].__setitem__(0, float('nan')), 'NaN'),
                          (lambda s: s.pop('initial'), 'initial')):
        edited = sampler.state_dict()
        edit(edited)
        with pytest.raises(ValueError, match=f'not a saved {name} state: .*{message}'):
            sampler_class(name).from_state_dict(edited)
    again = sampler_class(name).from_state_dict(state)
    np.testing.assert_array_equal(again.ask(), sampler.ask())
