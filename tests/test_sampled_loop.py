"""The sampled loop of u = -K x (ROS-free): its spectral radius, the discrete LQR on the car
sampled with the force held, and the controller's warning of a K unstable as sampled, each
checked against the car sampled by the tests' own matrix exponential and DARE
(tests/support/sampled.py)."""

import os

import numpy as np
import pytest
from support.sampled import reference_dlqr, reference_model, reference_radius
import yaml

from qc_bringup.run_setup import config_dir
from qc_controller.lqr import lqr_gains
from qc_controller.sampled_loop import ASSUMED_PLANT_DT, SampledLoopCheck, sampled_loop_radius
from qc_model.conventions import StateConvention
from qc_model.vehicle import vehicle_preset

CAR = vehicle_preset('table1')
LARGE_Q, LARGE_R = [1e8] * 4, 1e-10  # poles far beyond what a 4 ms hold can follow
MODEST_Q, MODEST_R = [1000.0, 10.0, 5000.0, 1.0], 1e-4


@pytest.mark.parametrize('convention', list(StateConvention))
@pytest.mark.parametrize('dt', [0.0005, 0.004, 0.02])
def test_the_radius_is_that_of_the_loop_sampled_here(convention, dt):
    for gains in ([0.0] * 4, lqr_gains(CAR, MODEST_Q, MODEST_R, convention),
                  [-60000.0, 0.0, 0.0, 0.0], lqr_gains(CAR, LARGE_Q, LARGE_R, convention)):
        expected = reference_radius(convention, dt, gains)
        assert sampled_loop_radius(CAR, gains, convention, dt) == pytest.approx(expected,
                                                                                rel=1e-9)
    # the convention may be named as the parameter names it
    assert sampled_loop_radius(CAR, gains, convention.value, dt) == pytest.approx(expected,
                                                                                  rel=1e-9)


def test_the_passive_car_is_stable_sampled_and_a_destabilising_k_is_not():
    # open loop, the slowest mode is the body's, about exp(-0.707 dt) a step
    assert sampled_loop_radius(CAR, [0.0] * 4, 'absolute', 0.004) == pytest.approx(
        np.exp(-0.707 * 0.004), abs=1e-5)
    assert sampled_loop_radius(CAR, [-60000.0, 0.0, 0.0, 0.0], 'absolute', 0.001) > 1.0


@pytest.mark.parametrize('convention', list(StateConvention))
def test_large_weights_are_unstable_sampled_when_designed_continuous_but_not_discrete(
        convention):
    dt = 0.004
    continuous = lqr_gains(CAR, LARGE_Q, LARGE_R, convention)
    # stable as designed: every pole of A - B K in the left half plane
    A, B = reference_model(convention)
    assert (np.linalg.eigvals(A - B @ continuous.reshape(1, 4)).real < 0).all()
    assert sampled_loop_radius(CAR, continuous, convention, dt) >= 1.0
    discrete = lqr_gains(CAR, LARGE_Q, LARGE_R, convention, design='discrete', dt=dt)
    np.testing.assert_allclose(discrete, reference_dlqr(convention, dt, LARGE_Q, LARGE_R),
                               rtol=1e-6)
    assert sampled_loop_radius(CAR, discrete, convention, dt) < 1.0


@pytest.mark.parametrize('convention', list(StateConvention))
@pytest.mark.parametrize('dt', [0.001, 0.004, 0.01])
def test_the_discrete_design_is_the_dare_of_the_car_sampled_here(convention, dt):
    K = lqr_gains(CAR, MODEST_Q, MODEST_R, convention, design='discrete', dt=dt)
    np.testing.assert_allclose(K, reference_dlqr(convention, dt, MODEST_Q, MODEST_R),
                               rtol=1e-8)
    assert reference_radius(convention, dt, K) < 1.0


def test_scaling_q_and_r_together_leaves_the_discrete_k_as_it_is():
    """Why the weights are taken per step as given: sum_k (x'Qx + r u^2) dt is the same
    cost with both scaled by dt."""
    dt = 0.004
    K = reference_dlqr(StateConvention.ABSOLUTE, dt, MODEST_Q, MODEST_R)
    scaled = reference_dlqr(StateConvention.ABSOLUTE, dt, np.multiply(MODEST_Q, dt),
                            MODEST_R * dt)
    np.testing.assert_allclose(scaled, K, rtol=1e-8)


def test_the_discrete_k_approaches_the_continuous_one_as_dt_shrinks():
    continuous = lqr_gains(CAR, [1000.0] * 4, 1e-4)
    errors = [np.abs(lqr_gains(CAR, [1000.0] * 4, 1e-4, design='discrete', dt=dt)
                     - continuous).max() / np.abs(continuous).max()
              for dt in (1e-3, 1e-4, 1e-5, 1e-6)]
    # first order in dt: a tenth the step, a tenth the difference
    for coarse, fine in zip(errors, errors[1:]):
        assert fine == pytest.approx(coarse / 10.0, rel=0.1)
    assert errors[-1] < 1e-3


@pytest.mark.parametrize('design, dt, words', [
    ('exact', 0.004, ["lqr_design = 'exact'", "'continuous'", "'discrete'"]),
    ('discrete', None, ['discrete', 'dt', 'None']),
    ('discrete', 0.0, ['discrete', 'dt', '0.0']),
    ('discrete', float('nan'), ['discrete', 'dt', 'nan'])])
def test_a_design_it_cannot_make_is_refused_naming_why(design, dt, words):
    with pytest.raises(ValueError) as error:
        lqr_gains(CAR, MODEST_Q, MODEST_R, design=design, dt=dt)
    for word in words:
        assert word in str(error.value)


@pytest.mark.parametrize('gains, dt, word', [
    ([1.0, 2.0, 3.0], 0.004, 'gains'), ([float('inf'), 0, 0, 0], 0.004, 'gains'),
    ([0.0] * 4, 0.0, 'dt'), ([0.0] * 4, float('nan'), 'dt')])
def test_the_radius_of_bad_gains_or_dt_is_refused_naming_them(gains, dt, word):
    with pytest.raises(ValueError, match=word):
        sampled_loop_radius(CAR, gains, 'absolute', dt)


def test_the_dt_assumed_is_the_plants_default():
    """The plant's parameter file holds its defaults (tests/test_config_files.py)."""
    with open(os.path.join(config_dir(), 'plant.yaml'), encoding='utf-8') as f:
        plant = yaml.safe_load(f)['/**/plant']['ros__parameters']
    assert plant['dt'] == ASSUMED_PLANT_DT


def test_the_warning_names_radius_dt_and_remedy_once_per_k_and_dt():
    check = SampledLoopCheck()
    assert check.dt == ASSUMED_PLANT_DT and 'assumed' in check.where()
    unstable = lqr_gains(CAR, LARGE_Q, LARGE_R)
    text = check.warning(CAR, unstable, StateConvention.ABSOLUTE)
    radius = reference_radius(StateConvention.ABSOLUTE, ASSUMED_PLANT_DT, unstable)
    assert f'{radius:.5g}' in text and 'dt 0.001 s' in text and 'assumed' in text
    assert 'lqr_design:=discrete' in text and 'smaller dt' in text
    assert check.warning(CAR, unstable, StateConvention.ABSOLUTE) == ''  # once
    assert check.heard(0.004) is True and check.heard(0.004) is False
    again = check.warning(CAR, unstable, StateConvention.ABSOLUTE)  # a new dt: a new pair
    radius = reference_radius(StateConvention.ABSOLUTE, 0.004, unstable)
    assert f'{radius:.5g}' in again and 'dt 0.004 s' in again and 'assumed' not in again
    assert check.warning(CAR, unstable, StateConvention.ABSOLUTE) == ''
    # a K stable at this dt: nothing to say, as often as it is asked
    for _ in range(2):
        assert check.warning(CAR, lqr_gains(CAR, LARGE_Q, LARGE_R, design='discrete',
                                            dt=0.004), StateConvention.ABSOLUTE) == ''
