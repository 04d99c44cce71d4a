"""The tuner's ROS-free parts: ITSE, the offline backend, search spaces, checkpoint and resume.

The offline backend is checked against the tests' own exact integration (reference_model.py)
and scipy's trapezoid, not against its own output.
"""

import json
import math

import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.linalg import solve_continuous_are
from support.reference_model import TABLE1, closed_loop_trajectory, state_space

from qc_analysis.itse import ITSE_SIGNALS, error_signal, itse
from qc_road.profiles import RoadProfile
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.offline import CHUNK, offline_itse, simulate
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.spaces import default_bounds, gains_of
from qc_tuner.study import Study, TuningSettings

LQR_ABSOLUTE = [291.6, 2918.8, -21633.0, -1884.8]
TUNED = [940.1, 2655.8, -863.9, -1000.0]


def reference_itse(spec, gains, signal='z1-zr'):
    """ITSE by the tests' own integration and scipy's trapezoid."""
    time = np.arange(spec.steps + 1) * spec.dt
    road, _ = spec.road.sample(time)
    states, _ = closed_loop_trajectory(road, gains, spec.state_convention, spec.dt)
    error = {'z1-zr': states[:, 0] - road, 'z1': states[:, 0],
             'z1-z2': states[:, 0] - states[:, 2], 'z2-zr': states[:, 2] - road,
             'z1_rate': states[:, 1]}[signal]
    return trapezoid(time * error ** 2, time), states


def test_itse_of_a_constant_error_is_exact():
    time = np.linspace(0.0, 2.0, 201)
    assert itse(time, np.full(201, 3.0)) == pytest.approx(9.0 * 2.0 ** 2 / 2, rel=1e-12)


def test_itse_matches_scipy_trapezoid_along_any_axis():
    rng = np.random.default_rng(3)
    time = np.cumsum(rng.uniform(0.001, 0.01, 300))
    error = rng.normal(size=(300, 5))
    expected = trapezoid(time[:, None] * error ** 2, time, axis=0)
    np.testing.assert_allclose(itse(time, error, axis=0), expected, rtol=1e-12)
    assert itse(time, error[:, 2]) == pytest.approx(expected[2], rel=1e-12)
    with pytest.raises(ValueError, match='n >= 2'):
        itse(time, error[:10, 0])


def test_an_unknown_itse_signal_is_refused_naming_the_allowed():
    with pytest.raises(ValueError, match="itse_signal = 'z3'.*'z1-zr'"):
        error_signal('z3', 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match='itse_signal'):
        EpisodeSpec(itse_signal='body')


@pytest.mark.parametrize('convention', ['absolute', 'deflection'])
@pytest.mark.parametrize('road', [RoadProfile('pothole'), RoadProfile('bump', 0.08),
                                  RoadProfile('rough', 0.02, start_time=0.2, frequency=2.0)])
def test_offline_states_match_an_independent_exact_integration(convention, road):
    spec = EpisodeSpec(road=road, dt=0.002, duration=2.0, state_convention=convention)
    gains = np.array([LQR_ABSOLUTE, TUNED, [0.0] * 4])
    episodes = simulate(spec, gains)
    for column, k in enumerate(gains):
        _, expected = reference_itse(spec, k)
        got = episodes.states[:, :, column]
        scale = np.abs(expected).max(axis=0)
        np.testing.assert_allclose(got / scale, expected / scale, rtol=0, atol=1e-9)


@pytest.mark.parametrize('signal', sorted(ITSE_SIGNALS))
def test_offline_itse_matches_an_independent_computation(signal):
    spec = EpisodeSpec(dt=0.004, duration=3.0, itse_signal=signal)
    gains = np.array([LQR_ABSOLUTE, TUNED])
    costs = offline_itse(spec, gains)
    for cost, k in zip(costs, gains):
        expected, _ = reference_itse(spec, k, signal)
        assert cost == pytest.approx(expected, rel=1e-9)


def test_a_diverging_controller_costs_inf_and_leaves_the_others_alone():
    spec = EpisodeSpec(duration=2.0)
    costs = offline_itse(spec, [TUNED, [0.0, 0.0, 0.0, 5e4], [-1e3, 0.0, 0.0, 0.0]])
    assert costs[0] == pytest.approx(offline_itse(spec, [TUNED])[0], rel=1e-12)
    # positive wheel-velocity feedback of 5e4 N s/m pumps the wheel: unstable
    A, B, _ = state_space(**TABLE1)
    assert np.linalg.eigvals(A - B @ np.array([[0.0, 0.0, 0.0, 5e4]])).real.max() > 0
    assert costs[1] == math.inf


def test_more_episodes_than_a_chunk_give_the_same_costs():
    rng = np.random.default_rng(5)
    gains = rng.uniform(default_bounds('gains')[0], default_bounds('gains')[1], (CHUNK + 7, 4))
    spec = EpisodeSpec(duration=1.0)
    together = offline_itse(spec, gains)
    np.testing.assert_allclose(together[-7:], offline_itse(spec, gains[-7:]), rtol=1e-12)


def test_lqr_weights_give_the_riccati_gains_in_the_episodes_convention():
    spec = EpisodeSpec()
    position = np.array([[3.0, 2.0, 4.0, 1.0, -4.0]])
    gains = gains_of('lqr_weights', position, spec)[0]
    A, B, _ = state_space(**TABLE1)
    Q, R = np.diag(10.0 ** position[0, :4]), np.array([[1e-4]])
    P = solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(gains, (np.linalg.solve(R, B.T @ P))[0], rtol=1e-6)
    assert np.linalg.eigvals(A - B @ gains[None, :]).real.max() < 0
    with pytest.raises(ValueError, match="search_space = 'poles'"):
        gains_of('poles', position, spec)


def offline_evaluator(spec, calls=None):
    def evaluate(jobs):
        if calls is not None:
            calls.extend(job.name for job in jobs)
        return offline_itse(spec, [job.gains for job in jobs])
    return evaluate


def small_settings(**pso):
    spec = EpisodeSpec(duration=1.5)
    return TuningSettings(spec, PsoSettings(population=6, iterations=4, seed=11, **pso), runs=2)


def test_a_tuning_finds_better_gains_and_logs_every_iteration():
    settings = small_settings()
    lines = []
    result = Study(settings, offline_evaluator(settings.episode), lines.append).run()
    assert len(lines) == 4 and all('best ITSE' in line and 'episodes/s' in line
                                   and 'ETA' in line for line in lines)
    assert result['history'] == sorted(result['history'], reverse=True)
    assert result['episodes_scored'] == 2 * 6 * 4
    assert len({e['name'] for e in result['episodes']}) == 2 * 6 * 4
    # the result's best gains really cost what it says, by the independent integration
    expected, _ = reference_itse(settings.episode, result['best_gains'])
    assert result['best_itse'] == pytest.approx(expected, rel=1e-9)
    assert [run['seed'] for run in result['runs']] == [11, 12]
    assert result['settings']['itse_signal'] == 'z1-zr'
    assert result['settings']['road']['profile'] == 'pothole'


def test_a_resumed_tuning_gives_the_identical_result(tmp_path):
    settings = small_settings()
    checkpoint = str(tmp_path / 'tune.checkpoint.json')
    whole = Study(settings, offline_evaluator(settings.episode), lambda _: None).run()
    interrupted = Study(settings, offline_evaluator(settings.episode), lambda _: None,
                         checkpoint)
    interrupted.step()
    interrupted.step()
    del interrupted  # "killed" after iteration 2: only the checkpoint is left
    calls = []
    resumed = Study.resume(checkpoint, settings, offline_evaluator(settings.episode, calls),
                            lambda _: None)
    assert resumed.iteration == 2
    result = resumed.run()
    assert len(calls) == 2 * 2 * 6  # only iterations 3 and 4 were evaluated again
    for key in ('best_gains', 'best_itse', 'history', 'runs', 'episodes', 'settings'):
        assert result[key] == whole[key], key


def test_resume_refuses_a_checkpoint_of_other_settings(tmp_path):
    settings = small_settings()
    checkpoint = str(tmp_path / 'tune.checkpoint.json')
    tuning = Study(settings, offline_evaluator(settings.episode), lambda _: None, checkpoint)
    tuning.step()
    other = small_settings(c1=1.5)
    with pytest.raises(ValueError, match='c1 = 2.0, not 1.5'):
        Study.resume(checkpoint, other, offline_evaluator(settings.episode))
    (tmp_path / 'broken.json').write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match='cannot resume'):
        Study.resume(str(tmp_path / 'broken.json'), settings, None)
    json.loads((tmp_path / 'tune.checkpoint.json').read_text())  # plain JSON


def test_particles_without_a_design_cost_inf_and_are_not_run():
    spec = EpisodeSpec(duration=1.0)
    settings = TuningSettings(spec, PsoSettings(population=4, iterations=1, seed=2,
                                                lower=(-2, -2, -2, -2, -10),
                                                upper=(8, 8, 8, 8, -2)),
                              search_space='lqr_weights')
    calls = []
    result = Study(settings, offline_evaluator(spec, calls), lambda _: None).run()
    assert len(calls) == 4 and math.isfinite(result['best_itse'])
    with pytest.raises(ValueError, match="search_space 'lqr_weights' has 5 dimensions"):
        TuningSettings(spec, PsoSettings(seed=1), search_space='lqr_weights')
