"""Several cars at once: the ``cars`` entries parsed and refused with a reason, each car the
tuning's own with the entry's plant values, and a candidate's cost the mean (or the worst
car's mean) of its costs on every car and road, computed here episode by episode."""

from dataclasses import replace

import numpy as np
import pytest

from qc_model.exact_step import ActuatorTyreOptions
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.backends import OfflineBackend
from qc_tuner.cars import car_of, combined, parse_car
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.objectives import Objective
from qc_tuner.offline import offline_costs, passive_metrics
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.spaces import default_bounds
from qc_tuner.study import Study, TuningSettings

CARS = ('sprung_mass=240.0', 'sprung_mass=420.0,force_limit=1500.0')


def test_an_entry_is_plant_values_over_the_tuning_car():
    assert parse_car(' sprung_mass = 420.0 , force_limit=1500 ') == (
        ('force_limit', 1500.0), ('sprung_mass', 420.0))
    for text, reason in (('sprung_mass', 'is not of the form PARAM=VALUE'),
                         ('=3', 'is not of the form'),
                         ('mass=3', "'mass' is not a plant parameter a car sets; allowed: "
                          'sprung_mass, unsprung_mass'),
                         ('sprung_mass=heavy', "sprung_mass = 'heavy' is not a number"),
                         ('sprung_mass=inf', 'must be finite'),
                         ('sprung_mass=1,sprung_mass=2', 'sets sprung_mass twice')):
        with pytest.raises(ValueError, match=reason):
            parse_car(text)


def _settings(cars, car_cost='mean', roads=('bump', 'pothole'), **episode):
    spec = EpisodeSpec(state_convention='deflection', duration=1.5, **episode)
    lower, upper = default_bounds('gains', spec.vehicle, 'ride')
    return TuningSettings(spec, PsoSettings(lower=lower, upper=upper, population=6,
                                            iterations=3, seed=2),
                          objective=Objective('ride', car_cost=car_cost), roads=roads,
                          cars=tuple(parse_car(text) for text in cars))


def test_every_car_runs_every_road_and_the_labels_name_both():
    settings = _settings(CARS, realistic=RealisticSettings(ActuatorTyreOptions(2000.0)))
    specs = settings.road_specs()
    assert [spec.label for spec in specs] == ['bump@car0', 'pothole@car0', 'bump@car1',
                                              'pothole@car1']
    table1 = vehicle_preset('table1')
    assert specs[0].vehicle == table1.with_overrides(sprung_mass=240.0)
    assert specs[0].realistic.actuator.force_limit == 2000.0  # the tuning's own
    assert specs[3].vehicle == table1.with_overrides(sprung_mass=420.0)
    assert specs[3].realistic.actuator.force_limit == 1500.0
    assert settings.to_dict()['cars'] == {'car0': {'sprung_mass': 240.0}, 'car1': {
        'force_limit': 1500.0, 'sprung_mass': 420.0}}
    assert [s.label for s in _settings(()).road_specs()] == ['bump', 'pothole']
    assert car_of('iso8608_seed9001@car1') == 'car1' and car_of('bump') == ''


def test_a_car_the_plant_cannot_take_and_a_bad_car_cost_are_refused():
    with pytest.raises(ValueError, match=r"cars entry 'sprung_mass=-5'.*must be > 0"):
        _settings(('sprung_mass=-5',))
    with pytest.raises(ValueError, match='names the same car twice'):
        _settings(('sprung_mass=300', 'sprung_mass=300.0'))
    with pytest.raises(ValueError, match="car_cost = 'median' is not allowed; allowed: "
                       "'mean', 'worst'"):
        Objective('ride', car_cost='median')


@pytest.mark.parametrize('car_cost', ['mean', 'worst'])
def test_a_candidate_costs_the_mean_or_the_worst_cars_mean(car_cost):
    settings = _settings(CARS, car_cost)
    specs = settings.road_specs()
    passive = {spec.label: passive_metrics(spec) for spec in specs}
    result = Study(settings, OfflineBackend(specs, settings.objective, passive).evaluate,
                   lambda _: None).run()
    assert result['episodes_scored'] == 6 * 3 * 4
    # each episode again, car by car, built here from the preset and the entries
    gains = np.array([e['gains'] for e in result['episodes']])
    table1 = vehicle_preset('table1')
    per_car = []
    for mass, force_limit in ((240.0, 0.0), (420.0, 1500.0)):
        car = replace(settings.episode, vehicle=table1.with_overrides(sprung_mass=mass),
                      realistic=RealisticSettings(ActuatorTyreOptions(force_limit)))
        roads = []
        for profile in ('bump', 'pothole'):
            spec = replace(car, road=RoadProfile(profile=profile))
            roads.append(offline_costs(spec, settings.objective, gains, passive_metrics(spec)))
        per_car.append(np.mean(roads, axis=0))
    expected = np.mean(per_car, axis=0) if car_cost == 'mean' else np.max(per_car, axis=0)
    np.testing.assert_allclose([e['cost'] for e in result['episodes']], expected, rtol=1e-9)
    assert not np.allclose(per_car[0], per_car[1])  # the cars differ


def test_combined_is_the_mean_or_the_worst_cars_mean():
    costs = {'a@car0': np.array([1.0, 4.0]), 'b@car0': np.array([3.0, 0.0]),
             'a@car1': np.array([2.5, 1.0]), 'b@car1': np.array([2.5, 1.0])}
    np.testing.assert_allclose(combined(costs, 'mean'), [2.25, 1.5])
    np.testing.assert_allclose(combined(costs, 'worst'), [2.5, 2.0])
    assert combined({'bump': 0.7, 'pothole': 0.9}, 'worst') == pytest.approx(0.8)
