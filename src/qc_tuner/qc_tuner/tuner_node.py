"""``ros2 run qc_tuner tuner``: tune the controller's gains by PSO, over the middleware.

Every setting is a parameter (``--ros-args -p name:=value``; ``ros2 param describe`` lists
them); the defaults are the paper's Table 2 protocol on its pothole. The tuner sets up each
worker set (road, plant and controller parameters), scores every particle by its objective (ITSE
by default) over one episode per road, logs one line per iteration, checkpoints after each,
measures the best gains and the baselines (passive, two plain LQRs) on every road, writes the
result (YAML) to ``output``, and re-runs the best gains on a worker while ``record`` records it.

    ros2 run qc_tuner tuner --ros-args -p workers:="['/car0', '/car1']" -p output:=tune.yaml
    ros2 run qc_tuner tuner --ros-args -p output:=tune.yaml -p resume:=true   # after a kill
"""

from dataclasses import replace
import math
import os
import signal
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from qc_analysis.itse import ITSE_SIGNALS
from qc_common import topics
from qc_common.node_main import check_environment, ignore_further_interrupts
from qc_common.params import declare, parameter_values
from qc_common.spin import make_hot_group, spinner_for
from qc_common.startup import BadInput, check_output, entry_point, init_rclpy
from qc_controller.lqg import STATE_SOURCES
from qc_model.conventions import CONVENTIONS
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.ranges import (
    ACTUATOR_TIME_CONSTANT_RANGE,
    DIVERGENCE_LIMIT_RANGE,
    DT_RANGE,
    FORCE_LIMIT_RANGE,
    NOISE_SEED_RANGE,
    PROCESS_NOISE_RANGE,
    ROAD_CORNER_RANGE,
    TUNING_DURATION_RANGE,
)
from qc_model.vehicle import PHYSICAL_FIELDS, PRESETS, vehicle_from_parameters
from qc_road.profiles import PROFILES
from qc_road.road_parameters import declare_road_parameters, road_from_parameters
from qc_tuner.comparison import baseline_designs, compare, format_change
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.objectives import OBJECTIVES, PENALTY_BASE, Objective
from qc_tuner.offline import offline_costs, offline_metrics
from qc_tuner.pareto import non_dominated, normalised_pair, plot_front, weightings
from qc_tuner.pso import BOUNDARIES, VARIANTS, PsoSettings
from qc_tuner.results import software_versions, write_result
from qc_tuner.search_space import SEARCH_SPACES, default_bounds
from qc_tuner.tuning import Tuning, TuningSettings
from qc_tuner.workers import TunerError, WorkerPool

BACKENDS = ('middleware', 'offline')
IDEAL = RealisticSettings()


class TunerNode(Node):
    """Declares the tuner's parameters; ``settings()`` reads them into checked settings."""

    def __init__(self):
        super().__init__('tuner')
        def d(*args, **kwargs):
            declare(self, *args, **kwargs)
        # the swarm (Table 2)
        d('population', 20, 'particles per swarm', 1, 100000)
        d('iterations', 50, 'swarm iterations per run', 1, 100000)
        d('runs', 1, 'independent runs (seeds seed, seed+1, ...); the paper made 20', 1, 10000)
        d('variant', 'gbest_iwm', 'PSO variant', choices=VARIANTS)
        d('c1', -1.0, 'cognitive weight; negative: the variant\'s (2, constriction 2.05)',
          -1.0, 100.0)
        d('c2', -1.0, 'social weight; negative: the variant\'s (2, constriction 2.05)',
          -1.0, 100.0)
        d('iwm_average', False, 'gbest_iwm: one w from the swarm-average pbest cost')
        d('velocity_clamp', 0.2, 'largest |velocity| as a fraction of each range; 0: none',
          0.0, 10.0)
        d('boundary', 'clip', 'what a particle leaving the bounds does', choices=BOUNDARIES)
        d('seed', 1, 'random seed of run 0; -1 picks one (and the result records it)',
          -1, 2 ** 31 - 1)
        d('search_space', 'gains', 'gains: K itself; lqr_weights: log10 of diag Q and R',
          choices=SEARCH_SPACES)
        for side in ('lower', 'upper'):
            self.declare_parameter(f'{side}_bounds', Parameter.Type.DOUBLE_ARRAY)
        self.declare_parameter('seed_designs', Parameter.Type.STRING_ARRAY)
        # the objective
        d('objective', 'itse', 'itse: the paper; ride: ISO 2631-1 Wk RMS body acceleration '
          "over the passive car's (+ road_holding_weight x RMS dynamic tyre load over its)",
          choices=OBJECTIVES)
        d('road_holding_weight', 0.0, 'ride: weight of the normalised RMS dynamic tyre load',
          0.0, 1e6)
        d('travel_limit', 0.0, 'largest allowed peak |z1 - z2| [m]; 0: no limit', 0.0, 10.0)
        d('force_limit', 0.0, 'largest allowed peak |u| [N]; 0: no limit', 0.0, 1e9)
        d('no_lift_off', False, 'the wheel must never leave the road')
        d('pareto_points', 0, 'ride: also tune this many road-holding weights (log-spaced '
          '0.01 .. 100) and keep the non-dominated set; 0: none', 0, 100)
        self.declare_parameter('roads', Parameter.Type.STRING_ARRAY)
        # the episode
        declare_road_parameters(self, 'road.')
        d('vehicle', 'table1', 'the plant\'s vehicle preset', choices=sorted(PRESETS))
        for name in PHYSICAL_FIELDS:
            d(name, -1.0, f'{name} override; negative takes the preset value', -1.0, 1e9)
        spec = EpisodeSpec()
        d('dt', spec.dt, 'sample time of the episodes [s]', *DT_RANGE)
        d('duration', spec.duration, 'episode length [s]', *TUNING_DURATION_RANGE)
        d('state_convention', spec.state_convention, 'what the gains multiply',
          choices=CONVENTIONS)
        d('itse_signal', spec.itse_signal, 'the error e in ITSE = int t e^2 dt',
          choices=tuple(ITSE_SIGNALS))
        d('divergence_limit', spec.divergence_limit,
          'largest |state| before an episode diverges [m, m/s]', *DIVERGENCE_LIMIT_RANGE)
        # the realistic car: the plant's and controller's parameters of the same names
        real = spec.realistic
        d('plant.force_limit', 0.0, 'the actuator gives at most this force [N]; 0: no limit '
          '(force_limit above is the objective\'s limit on the command)', *FORCE_LIMIT_RANGE)
        d('plant.actuator_time_constant', 0.0, 'lag of the applied force [s]; 0: none',
          *ACTUATOR_TIME_CONSTANT_RANGE)
        d('plant.tire_lift_off', False, 'the tyre force never pulls: the wheel may leave the road')
        d('plant.noise_std', list(real.noise_std), 'sensor noise std per channel [m/s^2, '
          'm/s^2, m]')
        d('plant.noise_bias', list(real.noise_bias), 'sensor bias per channel')
        d('plant.noise_seed', real.noise_seed, 'seed of every episode\'s sensor noise',
          *NOISE_SEED_RANGE)
        d('controller.state_source', real.state_source, 'state: the exact state; estimator: '
          'a Kalman filter on the sensors (needs state_convention deflection)',
          choices=STATE_SOURCES)
        d('controller.process_noise', real.process_noise, "the filter's road-noise intensity "
          '[m^2/s]', *PROCESS_NOISE_RANGE)
        d('controller.sensor_noise', list(real.sensor_noise), "the filter's sensor noise std")
        d('controller.road_corner_frequency', real.road_corner_frequency,
          "the filter's road model corner [rad/s]", *ROAD_CORNER_RANGE)
        # where and how
        d('backend', 'middleware', 'middleware: node sets over DDS; offline: in-process',
          choices=BACKENDS)
        self.declare_parameter('workers', ['/'])
        d('connect_timeout', 30.0, 'wall time for the workers to connect [s]', 0.1, 3600.0)
        d('answer_timeout', 5.0, 'wall time a worker has to answer a request [s]', 0.1, 600.0)
        d('episode_timeout', 60.0, 'wall time an episode may take before its worker is '
          'dropped [s]', 1.0, 86400.0)
        d('output', 'tuning_result.yaml', 'result file (YAML)')
        d('checkpoint', '', 'checkpoint file, written after every iteration; empty: '
          '<output>.checkpoint.json')
        d('resume', False, 'continue the run saved in checkpoint')
        d('overwrite', False, 'replace an existing output and its checkpoint (else refused)')
        d('record_best', True, 're-run the best gains on a worker and record it')
        d('best_episode_bag', '', 'bag of the best episode; empty: <output without .yaml>_best')

    def settings(self):
        """(TuningSettings, dict of run options); ValueError naming a bad value."""
        v = parameter_values(self)
        vehicle = vehicle_from_parameters(v)
        realistic = RealisticSettings(
            ActuatorTyreOptions(v['plant.force_limit'], v['plant.actuator_time_constant'],
                                v['plant.tire_lift_off']),
            tuple(v['plant.noise_std']), tuple(v['plant.noise_bias']), v['plant.noise_seed'],
            v['controller.state_source'], v['controller.process_noise'],
            tuple(v['controller.sensor_noise']), v['controller.road_corner_frequency'])
        spec = EpisodeSpec(v['vehicle'], vehicle,
                           road_from_parameters(v, 'road.'),
                           v['dt'], v['duration'], v['state_convention'], v['itse_signal'],
                           v['divergence_limit'], realistic)
        if v['backend'] == 'offline' and not realistic.ideal:
            raise ValueError("backend = 'offline' runs the ideal car on its exact state; the "
                             'plant.* and controller.* settings given need the middleware '
                             "backend (backend:=middleware)")
        lower, upper = default_bounds(v['search_space'])
        lower = v['lower_bounds'] if v['lower_bounds'] is not None else lower
        upper = v['upper_bounds'] if v['upper_bounds'] is not None else upper
        seed = v['seed'] if v['seed'] >= 0 else int.from_bytes(os.urandom(3), 'little')
        pso = PsoSettings(v['population'], v['iterations'], v['variant'],
                          None if v['c1'] < 0 else v['c1'], None if v['c2'] < 0 else v['c2'],
                          tuple(lower), tuple(upper), v['iwm_average'],
                          velocity_clamp=v['velocity_clamp'], boundary=v['boundary'], seed=seed)
        objective = Objective(v['objective'], v['road_holding_weight'], v['travel_limit'],
                              v['force_limit'], v['no_lift_off'])
        for road in v['roads'] or ():
            if road not in PROFILES:
                raise ValueError(f'roads: {road!r} is not allowed; allowed: '
                                 + ', '.join(map(repr, PROFILES)))
        settings = TuningSettings(spec, pso, v['runs'], v['search_space'], objective,
                                  tuple(v['roads'] or ()), tuple(v['seed_designs'] or ()))
        if v['pareto_points']:
            weightings(v['pareto_points'])  # names a bad count
            if objective.name != 'ride':
                raise ValueError(f"pareto_points = {v['pareto_points']} needs objective 'ride' "
                                 f"(not {objective.name!r}): it trades comfort against road "
                                 'holding')
        if v['backend'] not in BACKENDS:
            raise ValueError(f"backend = {v['backend']!r} is not allowed; allowed: "
                             + ', '.join(map(repr, BACKENDS)))
        workers = list(v['workers'] or ())
        if v['backend'] == 'middleware' and (not workers or len(set(workers)) != len(workers)):
            raise ValueError(f'workers = {workers} must name one or more node set namespaces, '
                             'each once')
        output = v['output']
        if not output:
            raise ValueError("output = '' must name the result file")
        stem = output[:-5] if output.endswith('.yaml') else output
        options = {
            'backend': v['backend'], 'workers': [w if w != '/' else '' for w in v['workers']],
            'connect_timeout': v['connect_timeout'], 'answer_timeout': v['answer_timeout'],
            'episode_timeout': v['episode_timeout'], 'output': output,
            'checkpoint': v['checkpoint'] or f'{output}.checkpoint.json',
            'resume': v['resume'], 'overwrite': v['overwrite'],
            'record_best': v['record_best'],
            'pareto_points': v['pareto_points'], 'pareto_plot': f'{stem}_pareto.png',
            'best_episode_bag': v['best_episode_bag'] or f'{stem}_best'}
        return settings, options


def _interrupt(signum, frame):
    raise KeyboardInterrupt()


@entry_point('tuner')
def main(args=None):
    error = check_environment()
    if error:
        raise BadInput(error)
    signal.signal(signal.SIGTERM, _interrupt)  # leave the checkpoint, stop the recorder
    init_rclpy(args)
    node = spinner = None
    options = {}
    try:
        try:
            node = TunerNode()
            settings, options = node.settings()
        except (ValueError, TypeError) as exc:
            raise BadInput(f'bad parameter: {exc}') from None
        check_outputs(options)
        spinner = spinner_for(node, make_hot_group())
        return _tune(node, spinner, settings, options)
    except TunerError as exc:
        print(f'tuner: {exc}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return _interrupted(options)
    finally:
        ignore_further_interrupts()
        for release in (spinner and spinner.shutdown, node and node.destroy_node):
            if release:
                release()
        rclpy.try_shutdown()


def check_outputs(options) -> None:
    """Refuse, before any work, every file the tuning would write that cannot be written or
    that holds what a user made earlier (BadInput naming it): ``output`` and its checkpoint
    unless ``resume`` or ``overwrite``, the best episode's bag in any case."""
    keep = options['resume'] or options['overwrite']
    check_output(options['output'], 'output', overwrite=keep,
                 how_to_overwrite='overwrite:=true (resume:=true continues its checkpoint)')
    checkpoint = options['checkpoint']
    if os.path.exists(checkpoint) and not keep and not os.path.isdir(checkpoint):
        raise BadInput(f'checkpoint {checkpoint!r} of an earlier tuning exists: continue it '
                       'with resume:=true, or start afresh with overwrite:=true')
    check_output(checkpoint, 'checkpoint', overwrite=True)
    if options['record_best']:
        check_output(options['best_episode_bag'], 'best_episode_bag', directory=True)


def _interrupted(options) -> int:
    """Exit status of a tuning stopped by SIGINT or SIGTERM: 0 once it has saved a checkpoint
    (it says how to go on), 130 before."""
    checkpoint = options.get('checkpoint')
    if checkpoint and os.path.isfile(checkpoint):
        print(f'tuner: interrupted; the tuning so far is saved in {checkpoint}: continue it '
              f"with -p output:={options['output']} -p resume:=true", file=sys.stderr)
        return 0
    print('tuner: interrupted before the first checkpoint', file=sys.stderr)
    return 130


def _tune(node, spinner, settings, options) -> int:
    log = node.get_logger().info
    started = time.monotonic()
    for path in (options['output'], options['checkpoint']):  # checked: they can be made
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    specs = settings.road_specs()
    objective = settings.objective
    # the ride objective's normaliser, the same number for both backends (offline is exact)
    # (no force, so no actuator or estimator matters: the ideal car's, exact but for lift-off)
    passive = {spec.road.profile: _first(offline_metrics(replace(spec, realistic=IDEAL),
                                                         [[0.0] * 4])) for spec in specs}
    pool = None
    if options['backend'] != 'offline':
        pool = WorkerPool(node, spinner, options['workers'], specs[0], log,
                          options['answer_timeout'], options['episode_timeout'], objective)
        pool.connect(options['connect_timeout'])
        pool.use_road(specs[0], passive[specs[0].road.profile])
    evaluate = _evaluator(pool, specs, objective, passive)
    checkpoint = options['checkpoint']
    if options['resume'] and os.path.exists(checkpoint):
        try:
            tuning = Tuning.resume(checkpoint, settings, evaluate, log)
        except ValueError as exc:
            raise TunerError(str(exc)) from None
        log(f'resuming {checkpoint} after iteration {tuning.iteration}')
    else:
        if options['resume']:
            log(f'resume: no checkpoint {checkpoint} yet, starting afresh')
        tuning = Tuning(settings, evaluate, log, checkpoint)
    spec = settings.episode
    total = settings.runs * settings.pso.population * settings.pso.iterations
    log(f'tuning {settings.search_space} by {settings.pso.variant} PSO: {settings.runs} run(s) x '
        f'{settings.pso.iterations} iterations x {settings.pso.population} particles = {total} '
        f'candidates x {len(specs)} road(s) ({", ".join(s.road.profile for s in specs)}), '
        f'episodes of {spec.steps} steps (dt {spec.dt} s, {spec.duration} s), objective '
        f'{_describe(objective, spec)}, seed {settings.pso.seed}'
        + (f', seeded with {", ".join(settings.seed_designs)}' if settings.seed_designs else '')
        + f', backend {options["backend"]}')
    result = tuning.run()
    result['backend'] = options['backend']
    result['versions'] = software_versions()
    if pool is not None:
        result['workers'] = {'used': [w.namespace or '/' for w in pool.workers] + [
            d.split(':', 1)[0] for d in pool.dropped], 'dropped': pool.dropped,
            'episodes_rerun': pool.reruns}
        for episode in result['episodes']:
            episode['worker'] = pool.assignments.get(episode['name'])
    if not math.isfinite(result['best_cost']) or result['best_cost'] >= PENALTY_BASE:
        write_result(options['output'], result)
        raise TunerError(_infeasible(objective, specs, result, options['output']))
    measured = _measure(node, spinner, pool, settings, options, result, passive)
    result.update(measured)
    if options['pareto_points']:
        result.update(_pareto(pool, settings, options, passive, measured, log))
    result['tuning_wall_time'] = round(time.monotonic() - started, 3)
    write_result(options['output'], result)
    comparison = result['comparison']
    log(f'best cost {result["best_cost"]:.6g} with K = {result["best_gains"]} (run '
        f'{result["best_run"]}): {format_change(comparison["vs_passive_percent"])} against '
        'passive, '
        f'{format_change(comparison["vs_best_lqr_percent"])} against the best plain LQR '
        f'({comparison["best_lqr"]}); result in {options["output"]}; '
        f'{time.monotonic() - started:.1f} s in all')
    return 0


def _evaluator(pool, specs, objective, passive):
    """``evaluate(jobs)``: each job's cost, the mean over the roads, offline (``pool`` None)
    or on the pool's workers."""
    if pool is None:
        def evaluate(jobs):
            gains = [job.gains for job in jobs]
            return np.mean([offline_costs(spec, objective, gains, passive[spec.road.profile])
                            for spec in specs], axis=0)
        return evaluate

    def evaluate(jobs):
        pool.objective = objective
        costs = []
        for spec in specs:
            if len(specs) > 1 or pool.spec is not spec:
                pool.use_road(spec, passive[spec.road.profile])
            costs.append(pool.evaluate(jobs))
        return np.mean(costs, axis=0)
    return evaluate


def _pareto(pool, settings, options, passive, measured, log) -> dict:
    """Tune once per weighting, measure each best on every road, keep the non-dominated set
    (``pareto``) and draw it (``pareto_plot``)."""
    specs = settings.road_specs()
    points = []
    for weight in weightings(options['pareto_points']):
        weighted = replace(settings, objective=replace(settings.objective,
                                                       road_holding_weight=weight))
        log(f'pareto: tuning with road_holding_weight {weight:.4g}')
        best = Tuning(weighted, _evaluator(pool, specs, weighted.objective, passive),
                      log).run()
        metrics = {}
        for spec in specs:
            road = spec.road.profile
            if pool is None:
                metrics[road] = _first(offline_metrics(spec, [best['best_gains']]))
            else:
                pool.use_road(spec, passive[road])
                metrics[road] = pool.measure(f'pareto_{len(points)}_{road}', best['best_gains'],
                                             spec.state_convention)
        if best['best_cost'] < PENALTY_BASE:  # within the limits
            points.append({'road_holding_weight': weight, 'gains': best['best_gains'],
                           'cost': best['best_cost'], 'metrics': metrics})
    pairs = [normalised_pair(p['metrics'], passive) for p in points]
    front = [points[i] for i in non_dominated(pairs)]
    baselines = {name: normalised_pair(by_road, passive)
                 for name, by_road in measured['baselines'].items()}
    plot_front(options['pareto_plot'], [(p['road_holding_weight'], pair) for p, pair in
                                        zip(points, pairs) if p in front], baselines)
    log(f'pareto: {len(front)} of {len(points)} weightings non-dominated; picture in '
        f"{options['pareto_plot']}")
    return {'pareto': front, 'pareto_plot': options['pareto_plot']}


def _first(metrics: dict) -> dict:
    return {name: float(values[0]) for name, values in metrics.items() if name != 'diverged'}


def _describe(objective, spec) -> str:
    text = (f'ITSE of e = {spec.itse_signal}' if objective.name == 'itse' else
            'Wk RMS / passive' + (f' + {objective.road_holding_weight:g} x tyre load RMS / '
                                  'passive' if objective.road_holding_weight else ''))
    limits = [f'{name} {value:g} {unit}' for name, value, unit in (
        ('travel_limit', objective.travel_limit, 'm'),
        ('force_limit', objective.force_limit, 'N')) if value > 0]
    if objective.no_lift_off:
        limits.append('no lift-off')
    return text + (f' under {", ".join(limits)}' if limits else '')


def _infeasible(objective, specs, result, output) -> str:
    """Why no candidate met the limits, naming them and how close the best came."""
    best = _first(offline_metrics(specs[0], [result['best_gains']]))
    broken = []
    if objective.travel_limit > 0:
        broken.append(f'travel_limit {objective.travel_limit:g} m (best: peak travel '
                      f'{best["travel_peak"]:.4g} m)')
    if objective.force_limit > 0:
        broken.append(f'force_limit {objective.force_limit:g} N (best: peak force '
                      f'{best["force_peak"]:.4g} N)')
    if objective.no_lift_off:
        broken.append(f'no_lift_off (best: the dynamic tyre load takes '
                      f'{100 * best["lift_off_ratio"]:.0f} % of the static load)')
    return ('no candidate met the limits ' + '; '.join(broken) + ' on road '
            f'{specs[0].road.profile}: loosen them or widen the search (the tuning, without '
            f'feasible gains, is in {output})')


def _measure(node, spinner, pool, settings, options, result, passive) -> dict:
    """The best gains and the baselines on every road: over DDS on a worker (the best ones
    recorded when ``record_best``), or offline with the offline backend. Returns the result's
    ``best_metrics``, ``baselines``, ``comparison`` and ``best_episode``."""
    specs, objective = settings.road_specs(), settings.objective
    designs = baseline_designs(settings.episode.vehicle)
    if settings.episode.realistic.state_source == 'estimator':
        # an estimate has no absolute heights: the baselines that need none
        designs = {name: (gains, 'deflection') for name, (gains, convention) in designs.items()
                   if name == 'passive' or convention == 'deflection'}
    best = (result['best_gains'], settings.episode.state_convention)
    measured = {name: {} for name in ('tuned', *designs)}
    for spec in specs:
        road = spec.road.profile
        if pool is not None:
            pool.use_road(spec, passive[road])
        for name, (gains, convention) in designs.items():
            if pool is None:
                measured[name][road] = _first(offline_metrics(
                    _with_convention(spec, convention), [gains]))
            else:
                measured[name][road] = pool.measure(f'baseline_{name}_{road}', gains,
                                                    convention)
        if pool is None:
            measured['tuned'][road] = _first(offline_metrics(spec, [best[0]]))
    best_episode = None
    if pool is not None:
        if options['record_best']:
            best_episode = _record_best(spinner, pool, specs, passive, options, result,
                                        measured['tuned'])
        else:
            for spec in specs:
                pool.use_road(spec, passive[spec.road.profile])
                measured['tuned'][spec.road.profile] = pool.measure(
                    f'tuned_best_{spec.road.profile}', *best)
    tuned = measured.pop('tuned')
    comparison = compare(objective, tuned, measured, passive)
    if result['best_itse'] is None:
        result['best_itse'] = float(np.mean([m['itse'] for m in tuned.values()]))
    out = {'best_metrics': tuned, 'baselines': measured, 'comparison': comparison,
           'measured_by': 'middleware' if pool is not None else 'offline'}
    if best_episode is not None:
        out['best_episode'] = best_episode
    return out


def _with_convention(spec, convention):
    return replace(spec, state_convention=convention)


def _record_best(spinner, pool, specs, passive, options, result, tuned) -> dict:
    """Re-run the best gains on each road on the first worker left while ``record`` records
    its topics; fills ``tuned`` ({road: metrics}); returns the result's ``best_episode``."""
    from qc_bag.record import RECORDER_READY
    from qc_client.processes import start_node

    bag = options['best_episode_bag']
    namespace = pool.workers[0].namespace
    os.makedirs(os.path.dirname(os.path.abspath(bag)), exist_ok=True)
    names = topics.in_namespace(namespace, topics.EPISODE_TOPICS + (
        () if specs[0].realistic.ideal else topics.REALISTIC_TOPICS))
    # volatile: the bag holds the re-runs only, not the streams' history of the tuning episodes
    overrides = f'{bag}.qos_overrides.yaml'
    with open(overrides, 'w', encoding='utf-8') as f:
        f.writelines(f'{name}: {{durability: volatile}}\n' for name in names)
    recorder = start_node('qc_bag', 'record',
                          [*names, '-o', bag, '--qos-profile-overrides-path', overrides,
                           '--custom-data', f'qc.tuner.result={options["output"]}'],
                          f'{bag}.record.log', name='record')
    episodes = []
    try:
        if not recorder.wait_for_output(RECORDER_READY, options['connect_timeout'],
                                        spinner.spin_some):
            raise TunerError(f'the recorder did not start; its output is in '
                             f'{recorder.log_path}')
        for spec in specs:
            road = spec.road.profile
            name = f'tuned_best_{road}'

            def announce(client, name=name):
                client.announce_settings(name, client.node_settings(options['answer_timeout']),
                                         tuner_best_cost=result['best_cost'],
                                         seed=result['seed'])
            pool.use_road(spec, passive[road])
            tuned[road] = pool.measure(name, result['best_gains'], spec.state_convention,
                                       announce)
            episodes.append({'name': name, 'road': road, 'itse': tuned[road]['itse']})
    finally:
        recorder.stop()
    pool.log(f'best gains re-run on {namespace or "/"} on {len(specs)} road(s), recorded to '
             f'{bag}')
    return {'bag': bag, 'worker': namespace or '/', 'episodes': episodes,
            'itse': episodes[0]['itse'], 'outcome': 'done'}


if __name__ == '__main__':
    raise SystemExit(main())
