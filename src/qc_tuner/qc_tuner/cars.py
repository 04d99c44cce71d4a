"""Several cars at once (ROS-free): the tuner's ``cars`` entries, each a set of plant
parameters over the tuning's own car, and how one candidate's costs on every car and road
become one cost (``car_cost``).

A car is loaded, its actuator ages: a design tuned on one sprung mass can break the travel
limit or ride badly on another, so an engineer tunes for the range.

    car = parse_car('sprung_mass=420.0,force_limit=1500.0')   # sorted (name, value) pairs
    car_spec(spec, car, 'car1')                                # the episode on that car
    combined({'rough@car0': 0.7, 'rough@car1': 0.9}, 'worst')  # 0.9
"""

from dataclasses import replace
import math

import numpy as np

from qc_model.choices import not_allowed
from qc_model.vehicle import PHYSICAL_FIELDS

__all__ = ['CAR_COSTS', 'CAR_PARAMETERS', 'CARS_FORM', 'car_of', 'car_spec', 'combined',
           'parse_car']

CAR_PARAMETERS = (*PHYSICAL_FIELDS, 'force_limit', 'actuator_time_constant')
"""The plant parameters a ``cars`` entry may set: the car's physics and its actuator."""
CAR_COSTS = ('mean', 'worst')
"""``mean``: the mean over every car and road; ``worst``: the worst car's mean over roads."""
CARS_FORM = 'PARAM=VALUE[,PARAM=VALUE...], e.g. sprung_mass=420.0,force_limit=1500.0'


def parse_car(text: str) -> tuple:
    """The ``((parameter, value), ...)`` (sorted) a ``cars`` entry sets; ValueError naming
    the entry and what is allowed."""
    pairs = {}
    for part in str(text).split(','):
        name, equals, value = part.strip().partition('=')
        name = name.strip()
        if not equals or not name:
            raise ValueError(f'cars entry {text!r} is not of the form {CARS_FORM}')
        if name not in CAR_PARAMETERS:
            raise ValueError(f'cars entry {text!r}: {name!r} is not a plant parameter a car '
                             'sets; allowed: ' + ', '.join(CAR_PARAMETERS))
        if name in pairs:
            raise ValueError(f'cars entry {text!r} sets {name} twice')
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f'cars entry {text!r}: {name} = {value.strip()!r} is not a '
                             'number') from None
        if not math.isfinite(number):
            raise ValueError(f'cars entry {text!r}: {name} = {value.strip()} must be finite')
        pairs[name] = number
    return tuple(sorted(pairs.items()))


def car_spec(spec, overrides, name: str):
    """``spec`` (an EpisodeSpec) on the car ``overrides`` (``parse_car``) make of its own,
    named ``name``; ValueError naming a value the car cannot take."""
    values = dict(overrides)
    actuator = {key: values.pop(key) for key in ('force_limit', 'actuator_time_constant')
                if key in values}
    try:
        return replace(spec, vehicle=spec.vehicle.with_overrides(**values),
                       realistic=replace(spec.realistic, actuator=replace(
                           spec.realistic.actuator, **actuator)), car=name)
    except ValueError as exc:
        text = ','.join(f'{key}={value:g}' for key, value in overrides)
        raise ValueError(f'cars entry {text!r}: {exc}') from None


def car_of(label: str) -> str:
    """The car a result label (``<road>`` or ``<road>@<car>``) is of ('' for the only one)."""
    return label.rpartition('@')[2] if '@' in label else ''


def combined(costs: dict, car_cost: str = 'mean'):
    """One cost of ``{label: cost}`` (each cost a number or an array over candidates): the
    mean over the labels, or with ``worst`` the largest of each car's mean over its roads."""
    if car_cost not in CAR_COSTS:
        raise ValueError(not_allowed('car_cost', car_cost, CAR_COSTS))
    if car_cost == 'mean':
        return np.mean(list(costs.values()), axis=0)
    by_car = {}
    for label, cost in costs.items():
        by_car.setdefault(car_of(label), []).append(cost)
    return np.max([np.mean(values, axis=0) for values in by_car.values()], axis=0)
