"""The semi-active damper without middleware: the offline episodes (the plant's own step)
against the tests' integration of the rule, the vectorised step against the single one, the
ride figures and the energy against the tests' own, the values refused, the semi-active
baselines fitted, the plain car as passive, and the which-suspension table's arithmetic."""

import math

import numpy as np
import pytest
from support.reference_model import TABLE1
from support.ride import body_acceleration, wk_rms
from support.semi_active import RANGE, coefficients, integrate

from qc_model.damped_step import DampedStep
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.baselines import fit_designs
from qc_tuner.baselines.damper_laws import DamperLawDesign
from qc_tuner.baselines.laws import DAMPER_LAW
from qc_tuner.baselines.passive import PlainCar
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.linear_law import LinearLaw
from qc_tuner.objectives import Objective
from qc_tuner.offline import (
    design_metrics,
    offline_design_cost,
    offline_episode_metrics,
    passive_metrics,
    simulate,
    simulate_law,
)
from qc_tuner.suspensions import suspension_rows

TAU = 0.01
SEMI = ActuatorTyreOptions(0.0, TAU, True, 'semi_active', RANGE)
POTHOLE = RoadProfile(profile='pothole', amplitude=0.1, start_time=0.2)
GAINS = [0.0, 3500.0, 0.0, -800.0]  # skyhook with a passive part, absolute state


def semi_spec(**changes):
    return EpisodeSpec(**{'road': POTHOLE, 'duration': 1.0,
                          'realistic': RealisticSettings(SEMI), **changes})


def test_offline_episodes_follow_the_rule_as_integrated_by_the_tests():
    spec = semi_spec()
    episodes = simulate(spec, [GAINS])
    states, _, _ = integrate(episodes.road_height, np.array(GAINS), spec.dt, TAU, True)
    got = episodes.states[:, :, 0]
    scale = np.abs(states).max(axis=0)
    np.testing.assert_allclose(got / scale, states / scale, rtol=0, atol=1e-7)
    # and the force actuator on the same gains rides otherwise
    active = simulate(EpisodeSpec(road=POTHOLE, duration=1.0,
                                  realistic=RealisticSettings(ActuatorTyreOptions(0.0, TAU, True))),
                      [GAINS]).states[:, :, 0]
    assert np.abs(active - got).max(axis=0)[0] > 0.1 * scale[0]


def switching(kind, low, high, crossover=2.0):
    """ADD and SH-ADD as Savaresi et al. write them: the damper at c_max or c_min."""
    alpha = 1.0 / (2.0 * math.pi * crossover)

    def law(x, acceleration):
        v = x[1] - x[3]
        if kind == 'sh_add' and x[1] ** 2 - alpha ** 2 * acceleration ** 2 > 0:
            hard = x[1] * v > 0
        else:
            hard = acceleration * v > 0
        return -(high if hard else low) * v
    return law


def test_offline_switching_laws_follow_the_tests_own_integration():
    spec = semi_spec()
    designs = [(DamperLawDesign('add'), DAMPER_LAW), (DamperLawDesign('sh_add', 2.0), DAMPER_LAW),
               (GAINS, 'absolute')]
    episodes = simulate_law(spec, LinearLaw.of_designs(spec, designs))
    for column, kind in enumerate(('add', 'sh_add')):
        states, _, _ = integrate(episodes.road_height, switching(kind, *RANGE), spec.dt, TAU,
                                 True)
        scale = np.abs(states).max(axis=0)
        np.testing.assert_allclose(episodes.states[:, :, column] / scale, states / scale,
                                   rtol=0, atol=1e-7)
    # a switching law has no range on a force actuator: it is not made (its episode diverges)
    active = EpisodeSpec(road=POTHOLE, duration=0.2)
    assert simulate_law(active, LinearLaw.of_designs(active, designs[:1])).diverged.all()


def test_the_vectorised_step_is_the_single_step_car_by_car():
    car = vehicle_preset('table1')
    stepper = DampedStep(quarter_car(car), car, 0.004, SEMI)
    rng = np.random.default_rng(3)
    gains = rng.normal(0.0, 3000.0, (6, 4))
    states, dampings = np.zeros((4, 6)), None
    singles = [(np.zeros(4), None) for _ in range(6)]
    road = np.where(np.arange(200) > 40, 0.1, 0.0)
    for k in range(len(road) - 1):
        commands = -np.sum(gains.T * states, axis=0)
        states, forces, dampings, body = stepper.step_many_damped(states, dampings, commands,
                                                                  road[k], road[k + 1])
        for i, (x, c) in enumerate(singles):
            one = stepper.step(x, 0.0, float(-gains[i] @ x), road[k], road[k + 1], c)
            singles[i] = (one.state, one.damping)
            assert one.applied_force == pytest.approx(forces[i], rel=1e-12, abs=1e-9)
            assert one.damping == pytest.approx(dampings[i], rel=1e-12)
            assert one.accelerations[0] == pytest.approx(body[i], rel=1e-9, abs=1e-9)
        np.testing.assert_allclose(states, np.array([s for s, _ in singles]).T, rtol=0,
                                   atol=1e-12)
    assert np.all((dampings >= RANGE[0]) & (dampings <= RANGE[1]))


def test_ride_figures_and_energy_are_the_tests_own():
    spec = semi_spec(state_convention='absolute')
    episodes = simulate(spec, [GAINS])
    metrics = offline_episode_metrics(spec, GAINS)
    x = episodes.states[:, :, 0]
    positions = np.column_stack([x[:, 0], x[:, 2], episodes.road_height])
    velocities = np.column_stack([x[:, 1], x[:, 3], episodes.road_rate])
    v = x[:, 1] - x[:, 3]
    c = coefficients(episodes.force[:, 0], v, spec.dt, TAU)
    # z1'' from state k on: eq. 4 with c_k in place of b1, i.e. b1's car plus -(c - b1) v
    acceleration = body_acceleration(positions, velocities, -(c - TABLE1['b1']) * v)
    assert metrics['wk_rms'] == pytest.approx(wk_rms(episodes.time, acceleration), rel=1e-6)
    assert metrics['actuator_energy'] == pytest.approx(float(np.sum(c[:-1] * v[:-1] ** 2)
                                                             * spec.dt), rel=1e-12)
    assert metrics['actuator_energy'] > 0


@pytest.mark.parametrize('changes, says', [
    ({'damping_range': (0.0, 100.0)}, 'damping_range = [0.0, 100.0]'),
    ({'damping_range': (900.0, 300.0)}, '0 < c_min <= c_max'),
    ({'damping_range': (300.0,)}, 'two finite numbers'),
    ({'damping_range': (300.0, math.nan)}, 'two finite numbers'),
    ({'damping_range': 'soft'}, "'soft'"),
    ({'actuator': 'hydraulic'}, "actuator = 'hydraulic' is not allowed; allowed: 'active', "
                                "'semi_active'"),
])
def test_bad_damper_settings_are_refused_naming_the_value(changes, says):
    with pytest.raises(ValueError) as refused:
        ActuatorTyreOptions(**{'actuator': 'semi_active', **changes})
    assert says in str(refused.value)


def test_semi_active_baselines_are_fitted_within_their_forms_and_passive_is_the_plain_car():
    spec = semi_spec(state_convention='deflection', duration=1.5)
    objective = Objective('ride', travel_limit=0.15)
    passive = {spec.label: passive_metrics(spec)}
    cost = offline_design_cost([spec], objective, passive)
    fits = fit_designs({'fixed_damping', 'groundhook', 'hybrid', 'skyhook_passive', 'add',
                        'sh_add'}, spec, cost, (100.0, 7.5e4), log=lambda _: None, coarse=True)
    assert fits['add']['gains'] == DamperLawDesign('add')
    crossover = fits['sh_add']['parameters']['crossover']
    assert fits['sh_add']['gains'] == DamperLawDesign('sh_add', crossover)
    assert 0.3 <= crossover <= 30.0
    k_fixed = fits['fixed_damping']['gains']
    c = fits['fixed_damping']['parameters']['damping']
    assert k_fixed == [0.0, c, 0.0, -c] and RANGE[0] <= c <= RANGE[1]
    assert fits['groundhook']['gains'][:3] == [0.0, 0.0, 0.0]
    sky, ground = (fits['hybrid']['parameters'][k] for k in ('sky_damping', 'ground_damping'))
    assert fits['hybrid']['gains'] == pytest.approx([0.0, sky, 0.0, -ground])
    sky, part = (fits['skyhook_passive']['parameters'][k]
                 for k in ('sky_damping', 'passive_damping'))
    assert fits['skyhook_passive']['gains'] == pytest.approx([0.0, sky + part, 0.0, -part])
    for fit in fits.values():  # each the cost it says
        assert fit['cost'] == pytest.approx(float(cost([(fit['gains'],
                                                         fit['state_convention'])])[0]),
                                            rel=1e-9)
    b1 = TABLE1['b1']
    assert fits['fixed_damping']['cost'] <= float(cost([([0.0, b1, 0.0, -b1],
                                                         'deflection')])[0]) + 1e-12
    # passive is the plain car: cost 1 on the ride objective, unlike no force asked of the damper
    plain = design_metrics(spec, PlainCar(), 'absolute')
    assert objective.cost(plain, passive[spec.label]) == pytest.approx(1.0, rel=1e-12)
    no_force = design_metrics(spec, [0.0] * 4, 'absolute')
    assert abs(objective.cost(no_force, passive[spec.label]) - 1.0) > 1e-3


def test_the_suspension_table_is_the_mean_over_roads_and_the_largest_travel():
    passive = {'a': {'wk_rms': 2.0}, 'b': {'wk_rms': 4.0}}
    design = {'a': {'wk_rms': 1.0, 'travel_peak': 0.1, 'tyre_load_rms_ratio': 0.2,
                    'actuator_energy': 10.0},
              'b': {'wk_rms': 3.0, 'travel_peak': 0.2, 'tyre_load_rms_ratio': 0.4,
                    'actuator_energy': 30.0}}
    [row] = suspension_rows({'semi-active': ('hybrid', design)}, passive, 0.15)
    assert row['wk_rms_ratio'] == pytest.approx((0.5 + 0.75) / 2)
    assert row['travel_peak'] == 0.2 and row['within_travel_limit'] is False
    assert row['tyre_load_rms_ratio'] == pytest.approx(0.3)
    assert row['energy'] == pytest.approx(20.0)
    assert row['design'] == 'hybrid'
