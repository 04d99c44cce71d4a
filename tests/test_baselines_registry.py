"""Baselines as a seam: the registry gives every design the tuner measures, fixed ones
designed for the car, fitted ones fitted to the tuning's cost; a baseline of one's own is one
class and one registry line."""

import numpy as np
import pytest

from qc_controller.lqr import lqr_gains, skyhook_gains
from qc_model.conventions import parse_convention
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.baselines import (
    BASELINES,
    FITTED,
    baseline_designs,
    design_parameters,
    fit_designs,
    fitted_for,
)
from qc_tuner.baselines.base import Baseline, least_cost
from qc_tuner.comparison import compare
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.objectives import Objective
from qc_tuner.offline import offline_design_cost, offline_episode_metrics, passive_metrics

CAR = vehicle_preset('table1')


def test_the_fixed_baselines_are_designed_for_the_car_by_python_control():
    designs = baseline_designs(CAR)
    assert list(designs) == ['passive', 'lqr_absolute', 'lqr_deflection']
    assert designs['passive'] == ([0.0] * 4, 'absolute')
    for convention in ('absolute', 'deflection'):
        gains, used = designs[f'lqr_{convention}']
        q, r = design_parameters(f'lqr_{convention}')['q_diag'], \
            design_parameters(f'lqr_{convention}')['r']
        np.testing.assert_allclose(gains, lqr_gains(CAR, [q] * 4, r,
                                                    parse_convention(convention)), rtol=1e-12)
        assert used == convention
    assert set(FITTED) == {'skyhook', 'comfort_lqr', 'discrete_comfort_lqr', 'preview_lq',
                           'fixed_damping', 'groundhook', 'hybrid', 'skyhook_passive', 'add',
                           'sh_add'}
    # the laws that need a look-ahead are designs to beat only on a car that has one
    assert set(fitted_for(EpisodeSpec())) == {'skyhook', 'comfort_lqr'}
    ahead = EpisodeSpec(realistic=RealisticSettings(lookahead_time=0.1))
    semi_active = {'fixed_damping', 'groundhook', 'hybrid', 'skyhook_passive', 'add', 'sh_add'}
    assert set(fitted_for(ahead)) == set(FITTED) - semi_active
    damper = EpisodeSpec(realistic=RealisticSettings(ActuatorTyreOptions(actuator='semi_active')))
    assert set(fitted_for(damper)) == {'skyhook', 'comfort_lqr'} | semi_active
    # every design of gains or weights is a point of a search space (a switching law is not)
    assert all(BASELINES[name].space for name in BASELINES if name not in ('add', 'sh_add'))


class WheelDamper(Baseline):
    """A baseline of one's own: a damper u = c z2' on the wheel's rate."""

    name = 'wheel_damper'
    fitted = True
    space = 'gains'

    def fit(self, spec, design_cost, skyhook_bounds, coarse=False):
        def design(c):
            return [0.0, 0.0, 0.0, float(c)], 'deflection'
        best, cost = least_cost(design_cost, np.linspace(-4000.0, 4000.0, 9), design)
        return {'gains': design(best)[0], 'state_convention': 'deflection',
                'parameters': {'damping': float(best)}, 'cost': cost}


def test_a_baseline_of_ones_own_is_one_class_and_one_registry_line(monkeypatch):
    monkeypatch.setitem(BASELINES, 'wheel_damper', WheelDamper())
    spec = EpisodeSpec(state_convention='deflection', duration=2.0,
                       road=RoadProfile(profile='bump'))
    objective = Objective('ride')
    passive = {spec.road.profile: passive_metrics(spec)}
    cost = offline_design_cost([spec], objective, passive)
    fits = fit_designs({'wheel_damper', 'skyhook'}, spec, cost, (100.0, 1e4), log=lambda _: None)
    assert set(fits) == {'wheel_damper', 'skyhook'}
    gains = fits['wheel_damper']['gains']
    assert fits['wheel_damper']['cost'] == pytest.approx(float(cost([(gains, 'deflection')])[0]),
                                                       rel=1e-8)  # batched: 1e-10 apart
    assert fits['wheel_damper']['cost'] <= float(cost([([0.0] * 4, 'deflection')])[0])
    designs = baseline_designs(CAR, fits)
    assert designs['wheel_damper'] == (gains, 'deflection')
    assert design_parameters('wheel_damper', fits) == fits['wheel_damper']['parameters']
    assert designs['skyhook'][0] == list(skyhook_gains(fits['skyhook']['parameters']['damping']))
    # judged with the others: on this road the fitted skyhook rides better than passive
    measured = {name: {'bump': offline_episode_metrics(spec, g) if c == 'deflection' else
                       offline_episode_metrics(EpisodeSpec(duration=2.0, road=spec.road), g)}
                for name, (g, c) in designs.items()}
    comparison = compare(objective, measured.pop('skyhook'), measured, passive)
    assert comparison['cost']['tuned'] < comparison['cost']['passive']
    assert 'wheel_damper' in comparison['cost']
