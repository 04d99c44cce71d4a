"""The PSO library on standard test functions with known optima, and its guarantees."""

import json

import numpy as np
import pytest

from qc_tuner.samplers.pso import ParticleSwarm, PsoSettings, constriction_factor


def sphere(x):
    return np.sum(x ** 2, axis=1)


def rosenbrock(x):
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2, axis=1)


def rastrigin(x):
    return 10.0 * x.shape[1] + np.sum(x ** 2 - 10.0 * np.cos(2 * np.pi * x), axis=1)


def minimise(cost, settings):
    swarm = ParticleSwarm(settings)
    while not swarm.done:
        swarm.tell(cost(swarm.ask()))
    return swarm


def bounds(half_width, d=4):
    return {'lower': (-half_width,) * d, 'upper': (half_width,) * d}


@pytest.mark.parametrize('variant, iterations, tolerance', [
    ('inertia', 150, 1e-6), ('constriction', 150, 1e-6),
    # the paper's weight stops the best particle (w = 0.1 at the gbest) while the others fly at
    # w up to 1.1: it converges early, here to about 1e-3
    ('gbest_iwm', 300, 1e-2)])
def test_sphere_reaches_its_minimum(variant, iterations, tolerance):
    swarm = minimise(sphere, PsoSettings(population=20, iterations=iterations, variant=variant,
                                         seed=1, **bounds(5.12)))
    assert swarm.best_cost < tolerance
    np.testing.assert_allclose(swarm.best_position, 0.0, atol=np.sqrt(tolerance))
    assert swarm.evaluations == 20 * iterations and len(swarm.history) == iterations
    assert all(b <= a for a, b in zip(swarm.history, swarm.history[1:]))  # never worse


@pytest.mark.parametrize('variant, iterations, tolerance', [
    ('constriction', 1500, 1e-4), ('inertia', 3000, 1e-2)])
def test_rosenbrock_reaches_its_minimum(variant, iterations, tolerance):
    swarm = minimise(rosenbrock, PsoSettings(population=40, iterations=iterations,
                                             variant=variant, seed=2, **bounds(2.048)))
    assert swarm.best_cost < tolerance
    np.testing.assert_allclose(swarm.best_position, 1.0, atol=0.1)


def test_rastrigin_reaches_its_global_minimum():
    # many local minima 1 apart: the best of a few seeded runs finds the global one at 0
    best = min(minimise(rastrigin, PsoSettings(population=40, iterations=400,
                                               variant='inertia', seed=seed, **bounds(5.12)))
               .best_cost for seed in range(4))
    assert best < 1e-6


def test_gbest_iwm_improves_on_rastrigin_and_rosenbrock():
    # the paper's variant converges fast but early: it must still beat its own starting swarm
    for cost, half_width in ((rastrigin, 5.12), (rosenbrock, 2.048)):
        swarm = minimise(cost, PsoSettings(population=20, iterations=50, seed=3,
                                           **bounds(half_width)))
        assert swarm.history[-1] < 0.2 * swarm.history[0]


def test_same_seed_same_history_and_resume_is_identical():
    settings = PsoSettings(population=12, iterations=30, seed=42, **bounds(5.12))
    full = minimise(rastrigin, settings)
    assert full.history == minimise(rastrigin, settings).history
    assert full.history != minimise(rastrigin, PsoSettings(**{**settings.__dict__,
                                                               'seed': 43})).history
    swarm = ParticleSwarm(settings)
    for _ in range(11):
        swarm.tell(rastrigin(swarm.ask()))
    saved = json.loads(json.dumps(swarm.state_dict()))  # through a file format
    resumed = ParticleSwarm.from_state_dict(saved)
    while not resumed.done:
        resumed.tell(rastrigin(resumed.ask()))
    assert resumed.history == full.history
    np.testing.assert_array_equal(resumed.best_position, full.best_position)


@pytest.mark.parametrize('variant', ['gbest_iwm', 'inertia', 'constriction'])
def test_non_finite_costs_never_poison_the_swarm(variant):
    def unstable_half(x):
        costs = sphere(x)
        costs[x[:, 0] > 0] = np.nan  # e.g. an unstable closed loop
        costs[x[:, 1] > 4] = np.inf
        return costs

    swarm = ParticleSwarm(PsoSettings(population=16, iterations=60, variant=variant, seed=5,
                                      **bounds(5.12)))
    while not swarm.done:
        positions = swarm.ask()
        assert np.isfinite(positions).all()
        swarm.tell(unstable_half(positions))
    assert np.isfinite(swarm.best_cost) and swarm.best_position[0] <= 0
    assert swarm.best_cost < 1e-2


def test_all_infinite_costs_keep_the_swarm_finite():
    swarm = ParticleSwarm(PsoSettings(population=5, iterations=4, seed=0, **bounds(1.0)))
    while not swarm.done:
        x = swarm.ask()
        assert np.isfinite(x).all() and (np.abs(x) <= 1.0).all()
        swarm.tell(np.full(5, np.nan))
    assert swarm.best_cost == np.inf


def test_bounds_are_kept_with_both_boundary_rules():
    for boundary in ('clip', 'reflect'):
        swarm = ParticleSwarm(PsoSettings(population=10, iterations=40, seed=9,
                                          velocity_clamp=0.0, boundary=boundary,
                                          **bounds(1.0)))
        while not swarm.done:
            x = swarm.ask()
            assert (np.abs(x) <= 1.0).all(), boundary
            swarm.tell(-np.sum(x, axis=1) + 10.0)  # pushes every particle to the upper bound
        np.testing.assert_allclose(swarm.best_position, 1.0, atol=0.02)


def test_paper_defaults_and_constriction_constants():
    settings = PsoSettings()
    assert (settings.population, settings.iterations, settings.c1, settings.c2) == (20, 50,
                                                                                      2.0, 2.0)
    assert settings.lower == (-1000.0,) * 4
    assert settings.upper == (100000.0, 100000.0, 100.0, 100.0)
    chi = constriction_factor(2.05, 2.05)
    assert chi == pytest.approx(0.7298, abs=1e-4) and chi * 2.05 == pytest.approx(1.49618,
                                                                                 abs=1e-5)


@pytest.mark.parametrize('changes, message', [
    ({'variant': 'bees'}, "variant = 'bees' is not allowed"), ({'population': 0}, 'population = 0'),
    ({'lower': (1.0,), 'upper': (0.0,)}, 'lower < upper'), ({'c1': -1.0}, 'c1 = -1.0'),
    ({'variant': 'constriction', 'c1': 2.0, 'c2': 2.0}, r'c1 \+ c2 > 4'),
    ({'boundary': 'wrap'}, "boundary = 'wrap' is not allowed")])
def test_bad_settings_name_the_value(changes, message):
    with pytest.raises(ValueError, match=message):
        PsoSettings(**changes)
