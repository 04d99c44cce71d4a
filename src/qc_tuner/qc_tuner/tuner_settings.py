"""The tuner's parameters read into checked settings: what decides the result
(``TuningSettings``) and how and where it runs (the options), ROS-free."""

import math
import os

from qc_common.ros_names import namespace_problem, node_path_problem
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.semi_active import check_actuator, check_damping_range
from qc_model.vehicle import vehicle_from_parameters
from qc_road.profiles import PROFILES
from qc_road.road_parameters import road_from_parameters
from qc_tuner.baselines.skyhook import skyhook_upper
from qc_tuner.cars import parse_car
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.objectives import Objective
from qc_tuner.offline import modelled_offline
from qc_tuner.parameter_space import ParameterSpace
from qc_tuner.pareto import weightings
from qc_tuner.run_options import RunOptions
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.spaces import default_bounds
from qc_tuner.study import TUNE, TuningSettings
from qc_tuner.validation import check_validation_seeds

__all__ = ['BACKENDS', 'SCORE_SOURCES', 'read_settings']

BACKENDS = ('middleware', 'offline')
SCORE_SOURCES = ('trajectory', 'state')


RIDE_SEEDS = ('skyhook', 'comfort_lqr')
"""What a ride tuning of gains is seeded with unless told: the designs an engineer fits first,
fitted before the search, so that it never ends worse than they ride."""


def objective_defaults(v: dict) -> dict:
    """``v`` with the defaults that depend on the objective for ``state_convention`` and
    ``seed_designs`` left unset (None): a ride tuning of gains is seeded with ``RIDE_SEEDS``
    on the deflection state, which holds them (the comfort LQR feeds back the tyre deflection;
    on the absolute state a car-scaled box of gains is nearly all unstable); any other tuning
    runs the paper's unseeded search on the absolute state."""
    ride = v['objective'] == 'ride' and not v['tune'] and v['search_space'] == 'gains'
    v = dict(v)
    if v['state_convention'] is None:
        v['state_convention'] = 'deflection' if ride else 'absolute'
    if v['seed_designs'] is None and ride:
        seeds = [design for design in RIDE_SEEDS
                 if design != 'comfort_lqr' or v['state_convention'] == 'deflection']
        v['seed_designs'] = seeds[:max(1, v['population'])]
    return v


def read_settings(v: dict):
    """(TuningSettings, RunOptions) from the tuner's parameter values ``v``
    (``{name: value}``; None: unset), the objective's defaults applied
    (``objective_defaults``); ValueError naming a bad value."""
    v = objective_defaults(v)
    spec = _episode_spec(v)
    space = _parameter_space(v)
    if space is not None:
        _refuse_what_the_tuner_sets(space, spec)
    objective = Objective(v['objective'], v['road_holding_weight'], v['travel_limit'],
                          v['force_limit'], v['no_lift_off'], v['car_cost'])
    for road in v['roads'] or ():
        if road not in PROFILES:
            raise ValueError(f'roads: {road!r} is not allowed; allowed: '
                             + ', '.join(map(repr, PROFILES)))
    settings = TuningSettings(spec, _search_settings(v, space, spec.vehicle), v['runs'],
                              TUNE if space else v['search_space'], objective,
                              tuple(v['roads'] or ()), tuple(v['seed_designs'] or ()),
                              space, tuple(v['seed_parameters'] or ()), v['sampler'],
                              tuple(parse_car(text) for text in v['cars'] or ()))
    if v['search_space'] == 'ride_weights' and (v['pareto_points'] or
                                                v['controller.state_source'] != 'state'):
        raise ValueError("search_space = 'ride_weights' tunes law preview_lq, which feeds back "
                         'the exact state (controller.state_source state) and sweeps no '
                         f"Pareto front (pareto_points 0, not {v['pareto_points']})")
    if v['pareto_points']:
        weightings(v['pareto_points'])  # names a bad count
        if objective.name != 'ride':
            raise ValueError(f"pareto_points = {v['pareto_points']} needs objective 'ride' "
                             f"(not {objective.name!r}): it trades comfort against road "
                             'holding')
    return settings, _run_options(v, settings)


def _episode_spec(v) -> EpisodeSpec:
    """The episode the parameters describe, checked against the backend that runs it."""
    reason = (check_actuator(v['plant.actuator'], 'plant.actuator')
              or check_damping_range(v['plant.damping_range'], 'plant.damping_range'))
    if reason:
        raise ValueError(reason)
    realistic = RealisticSettings(
        ActuatorTyreOptions(v['plant.force_limit'], v['plant.actuator_time_constant'],
                            v['plant.tire_lift_off'], v['plant.actuator'],
                            tuple(v['plant.damping_range'])),
        tuple(v['plant.noise_std']), tuple(v['plant.noise_bias']), v['plant.noise_seed'],
        v['controller.state_source'], v['controller.process_noise'],
        tuple(v['controller.sensor_noise']), v['controller.road_corner_frequency'],
        v['plant.lookahead_time'])
    spec = EpisodeSpec(v['vehicle'], vehicle_from_parameters(v),
                       road_from_parameters(v, 'road.'),
                       v['dt'], v['duration'], v['state_convention'], v['itse_signal'],
                       v['divergence_limit'], realistic)
    if v['backend'] == 'offline' and not modelled_offline(spec):
        raise ValueError("backend = 'offline' runs the car on its exact state without "
                         'sensor noise; the plant.noise_* and controller.* settings given '
                         'need the middleware backend (backend:=middleware)')
    if v['offline_first'] and not modelled_offline(spec):
        raise ValueError('offline_first = true needs a car the offline backend models (no '
                         'sensor noise, controller.state_source state)')
    return spec


def _search_settings(v, space, vehicle) -> PsoSettings:
    """The sampler's budget, box and seed (and the PSO's coefficients)."""
    if space is not None:
        lower, upper = space.bounds()
    else:
        lower, upper = default_bounds(v['search_space'], vehicle, v['objective'])
        lower = v['lower_bounds'] if v['lower_bounds'] is not None else lower
        upper = v['upper_bounds'] if v['upper_bounds'] is not None else upper
    seed = v['seed'] if v['seed'] >= 0 else int.from_bytes(os.urandom(3), 'little')
    return PsoSettings(v['population'], v['iterations'], v['variant'],
                       None if v['c1'] < 0 else v['c1'], None if v['c2'] < 0 else v['c2'],
                       tuple(lower), tuple(upper), v['iwm_average'],
                       velocity_clamp=v['velocity_clamp'], boundary=v['boundary'], seed=seed)


def _run_options(v, settings) -> RunOptions:
    if v['backend'] not in BACKENDS:
        raise ValueError(f"backend = {v['backend']!r} is not allowed; allowed: "
                         + ', '.join(map(repr, BACKENDS)))
    workers = list(v['workers'] or ())
    if v['backend'] == 'middleware' and (not workers or len(set(workers)) != len(workers)):
        raise ValueError(f'workers = {workers} must name one or more node set namespaces, '
                         'each once')
    for worker in workers:
        problem = namespace_problem(worker)
        if problem:
            raise ValueError(f'workers: {worker!r} is not a ROS namespace: {problem}')
    seeds = list(v['validation_seeds'] or ())
    reason = check_validation_seeds(seeds, settings.episode.road.seed)
    if reason:
        raise ValueError(reason)
    skyhook = v['skyhook_bounds']
    if skyhook is None:
        skyhook = [100.0, skyhook_upper(settings.episode.vehicle, settings.episode.dt)]
    skyhook = list(skyhook)
    if len(skyhook) != 2 or not all(math.isfinite(b) and b > 0 for b in skyhook) \
            or skyhook[0] >= skyhook[1]:
        raise ValueError(f'skyhook_bounds = {skyhook} must be [lower, upper] damping in '
                         'N s/m with 0 < lower < upper')
    controller = v['controller'].strip('/')
    if not controller or '/' in controller or node_path_problem(controller):
        raise ValueError(f"controller = {v['controller']!r} must name one node of each worker "
                         f"set{': ' + node_path_problem(controller) if controller else ''}")
    output = v['output']
    if not output:
        raise ValueError("output = '' must name the result file")
    stem = output[:-5] if output.endswith('.yaml') else output
    return RunOptions(
        v['backend'], tuple(w if w != '/' else '' for w in v['workers']), controller,
        v['connect_timeout'], v['answer_timeout'], v['episode_timeout'], v['score_from'],
        v['offline_first'], v['refine_iterations'], tuple(seeds), tuple(skyhook),
        v['pareto_points'], output, v['checkpoint'] or f'{output}.checkpoint.json',
        v['resume'], v['overwrite'], v['record_best'], v['best_episode_bag'] or f'{stem}_best',
        v['validation_bag'] or f'{stem}_validation', f'{stem}_pareto.png',
        f'{stem}_linear.png' if 'iso8608' in [r.road.profile for r in settings.road_specs()]
        else '')


def _refuse_what_the_tuner_sets(space, spec) -> None:
    """ValueError naming a ``tune`` entry of the road or the plant that the tuner sets on every
    worker for the episode (its road, car, dt, duration...): tuning it would change the test,
    not the design. The controller's are the design: those it may tune."""
    sets = spec.node_parameters()
    for entry in space.entries:
        if entry.node in ('road', 'plant') and entry.parameter in sets[entry.node]:
            value = sets[entry.node][entry.parameter]
            raise ValueError(
                f'tune entry /{entry.node}:{entry.parameter} names a parameter the tuner sets '
                f'on every worker set for the episode ({entry.parameter} = {value!r}, from its '
                f'own parameters; the {entry.node} parameters it sets: '
                f'{", ".join(sorted(sets[entry.node]))}): set it on the tuner instead, or tune '
                'a parameter of the controller')


def _parameter_space(v):
    """The ``tune`` entries as a ParameterSpace (None without them), checked against the
    settings a tune search cannot take."""
    controller = v['controller'].strip('/')
    if not v['tune']:
        if controller != 'controller':
            raise ValueError(f'controller = {controller!r} is a controller of yours: the tuner '
                             "sets gains on qc_controller only; name what to tune with tune")
        if v['seed_parameters']:
            raise ValueError('seed_parameters start a particle of a tune search; name what '
                             'to tune with tune')
        return None
    if v['search_space'] != 'gains':
        raise ValueError(f"tune and search_space are exclusive: search_space = "
                         f"{v['search_space']!r} (tune names what is searched)")
    refused = [name for name in ('lower_bounds', 'upper_bounds', 'seed_designs')
               if v[name]] + [name for name in ('offline_first', 'refine_iterations',
                                                'pareto_points') if v[name]]
    if v['backend'] != 'middleware':
        refused.append('backend offline')
    if refused:
        raise ValueError(f'tune cannot go with {", ".join(refused)}: its entries carry their '
                         'bounds, and its nodes are measured over DDS only')
    return ParameterSpace.parse(v['tune'])
