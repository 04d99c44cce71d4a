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

import os
import sys

from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from qc_analysis.itse import ITSE_SIGNALS
from qc_client.sil_client import SilError
from qc_common import interrupts
from qc_common.atomic_file import WriteFailed
from qc_common.node_main import (
    check_environment,
    ignore_further_interrupts,
    init_signals,
    quiet_half_built_executors,
    stopped_by_signal,
)
from qc_common.overrides import check_declared
from qc_common.params import declare, parameter_values
from qc_common.spin import make_hot_group, spinner_for
from qc_common.startup import BadInput, check_output, entry_point
from qc_common.usage import help_requested, print_usage
from qc_controller.lqg import STATE_SOURCES
from qc_model.conventions import CONVENTIONS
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
from qc_model.semi_active import ACTUATORS, DEFAULT_DAMPING_RANGE
from qc_model.vehicle import PHYSICAL_FIELDS, PRESETS
from qc_road.road_parameters import declare_road_parameters
from qc_tuner.cars import CAR_COSTS, CAR_PARAMETERS, CARS_FORM
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import OBJECTIVES
from qc_tuner.own_bags import check_tuning_bags
from qc_tuner.samplers import SAMPLERS
from qc_tuner.samplers.pso import BOUNDARIES, VARIANTS
from qc_tuner.spaces import SEARCH_SPACES
from qc_tuner.study import read_checkpoint
from qc_tuner.tuner_settings import BACKENDS, SCORE_SOURCES, read_settings
from qc_tuner.validation import (
    DEFAULT_VALIDATION_SEEDS,
)
from qc_tuner.workers import TunerError, WorkersLost


def _declare_search(node, d):
    """The tuner's parameters: the search (Table 2's swarm by default)."""
    d('sampler', 'pso', 'what proposes the candidates: pso (variant below), cmaes '
      '(CMA-ES, pycma) or random (quasi-random Sobol points, the floor)',
      choices=tuple(SAMPLERS))
    d('population', 20, 'candidates per iteration (particles, or CMA-ES\'s population)',
      1, 100000)
    d('iterations', 50, 'iterations per run (a batch of population candidates each)',
      1, 100000)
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
        node.declare_parameter(f'{side}_bounds', Parameter.Type.DOUBLE_ARRAY, _described(
            f'{side} corner of the search box, one number per dimension of search_space; '
            'unset: the space\'s own box (docs/parameters.md)'))
    node.declare_parameter('seed_designs', Parameter.Type.STRING_ARRAY, _described(
        'known designs that seed the first candidates of every run: lqr, passive, skyhook, '
        'comfort_lqr, preview_lq, discrete_comfort_lqr (docs/parameters.md); unset, a ride '
        'tuning of gains is seeded with skyhook and comfort_lqr'))
    node.declare_parameter('tune', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description='instead of gains, any double parameters of any node of each worker '
        'set: NODE:PARAM[INDEX]:LOW:HIGH[:log], e.g. /controller:lqr_r:1e-10:1e-2:log'))
    node.declare_parameter('seed_parameters', Parameter.Type.DOUBLE_ARRAY,
                           ParameterDescriptor(description='with tune: one value per '
                                               'entry, where one particle starts'))
    d('controller', 'controller', "the node of each worker set that answers state: "
      'controller (qc_controller, set up by the tuner) or one of yours (then tuned '
      'through tune only)')
    node.declare_parameter('skyhook_bounds', Parameter.Type.DOUBLE_ARRAY, _described(
        '[lower, upper] the fitted skyhook damping is searched in [N s/m]; unset: [100, '
        'min(100 sqrt(k1 M1), M1 / dt)]'))


def _declare_objective(node, d):
    """The tuner's parameters: the objective."""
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
    node.declare_parameter('roads', Parameter.Type.STRING_ARRAY, _described(
        'road profiles, each with the road.* settings; the cost is the mean over them '
        '(unset: road.profile alone)'))
    node.declare_parameter('cars', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
        description='score every candidate on each of these cars (and every road): entries '
        f'{CARS_FORM} over the plant\'s parameters {", ".join(CAR_PARAMETERS)}; none: the '
        'car above alone'))
    d('car_cost', 'mean', "with cars: mean (over every car and road) or worst (the worst "
      "car's mean over the roads)", choices=CAR_COSTS)
    node.declare_parameter('validation_seeds', list(DEFAULT_VALIDATION_SEEDS), _described(
        'seeds of the roads the result is judged on after tuning (each ISO road with each '
        'seed, each deterministic road at 0.8 and 1.2 times its amplitude); []: none'))


def _declare_episode(node, d):
    """The tuner's parameters: the episode and the realistic car."""
    declare_road_parameters(node, 'road.')
    d('vehicle', 'table1', 'the plant\'s vehicle preset', choices=sorted(PRESETS))
    for name in PHYSICAL_FIELDS:
        d(name, -1.0, f'{name} override; negative takes the preset value', -1.0, 1e9)
    spec = EpisodeSpec()
    d('dt', spec.dt, 'sample time of the episodes [s]', *DT_RANGE)
    d('duration', spec.duration, 'episode length [s]', *TUNING_DURATION_RANGE)
    node.declare_parameter('state_convention', Parameter.Type.STRING, _described(
        f'what the gains multiply: {", ".join(CONVENTIONS)}; unset: deflection for a ride '
        'tuning of gains (its seeds need it), else absolute'))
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
    d('plant.actuator', 'active', 'active: a force actuator; semi_active: a controllable '
      'damper in place of b1 (the gains give the force it is asked for)', choices=ACTUATORS)
    d('plant.damping_range', list(DEFAULT_DAMPING_RANGE),
      '[c_min, c_max] of the semi-active damper [N s/m]')
    d('plant.lookahead_time', 0.0, 'road the plant shows ahead of the wheel [s] (its '
      'lookahead_time; what law preview_lq and search_space ride_weights feed forward); 0: none',
      0.0, 60.0)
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


def _declare_running(node, d):
    """The tuner's parameters: where and how it runs, and what it writes."""
    d('backend', 'middleware', 'middleware: node sets over DDS; offline: in-process',
      choices=BACKENDS)
    d('refine_iterations', 0, 'then a second swarm in a box around the best (+- max(|x|, '
      '1 % of the range) in each dimension), seeded with it, for this many iterations; '
      '0: none', 0, 100000)
    d('offline_first', False, 'middleware: the swarm searches on the offline model of the '
      'car, then its best candidates are confirmed over DDS (every figure reported is '
      "measured over DDS); needs a car the offline backend models")
    d('score_from', 'trajectory', "middleware: score each episode from the plant's "
      'episode_trajectory (one message after its end) or from the state and '
      'actuator_force streams (a third reader of the loop, slower); the same floats',
      choices=SCORE_SOURCES)
    node.declare_parameter('workers', ['/'], _described(
        'namespaces of the node sets (road, plant, controller) the episodes are spread over'))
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
    d('validation_bag', '', "the plant's bag of the validation episodes (with "
      'record_best); empty: <output without .yaml>_validation')


def _described(text):
    return ParameterDescriptor(description=text)


def declare_tuner_parameters(node) -> None:
    """Declare every parameter of the tuner on ``node``."""
    def d(*args, **kwargs):
        declare(node, *args, **kwargs)
    for declare_group in (_declare_search, _declare_objective, _declare_episode,
                          _declare_running):
        declare_group(node, d)


class TunerNode(Node):
    """Declares the tuner's parameters; ``settings()`` reads them into checked settings."""

    def __init__(self):
        super().__init__('tuner')
        declare_tuner_parameters(self)

    def settings(self):
        """(TuningSettings, RunOptions); ValueError naming a bad value."""
        return read_settings(parameter_values(self))


def main(args=None):
    if help_requested(args):
        return print_usage('qc_tuner', 'tuner', __doc__, declare_tuner_parameters)
    return _tune(args)


@entry_point('tuner', hold=True)
def _tune(args=None):
    error = check_environment()
    if error:
        raise BadInput(error)
    init_signals(args)  # SIGTERM as Ctrl-C: leave the checkpoint, stop the recorder
    node = spinner = options = None
    try:
        try:
            check_declared(sys.argv if args is None else args, 'tuner',
                           declare_tuner_parameters, 'ros2 run qc_tuner tuner --help')
            node = TunerNode()
            settings, options = node.settings()
        except (ValueError, TypeError) as exc:
            raise BadInput(f'bad parameter: {exc}') from None
        check_outputs(options)
        # what runs the tuning, imported once its parameters passed (python-control, the
        # baselines): bad input is refused without that second of start-up
        from qc_tuner.pipeline import tune
        from qc_tuner.tuned_gains import TunedGains
        from qc_tuner.tuned_law import TunedLaw
        from qc_tuner.tuned_parameters import TunedParameters, resumed_settings

        if options.resume and os.path.lexists(options.checkpoint):
            try:  # checked before any work, as every input is
                read_checkpoint(options.checkpoint,
                                resumed_settings(settings, options.checkpoint))
            except ValueError as exc:
                raise BadInput(str(exc)) from None
        quiet_half_built_executors()
        spinner = spinner_for(node, make_hot_group())
        interrupts.release()
        subject = TunedParameters() if settings.parameter_space is not None else \
            TunedLaw() if settings.search_space == 'ride_weights' else TunedGains()
        return tune(node, spinner, settings, options, subject)
    except (WorkersLost, SilError) as exc:  # the sets stopped answering: it ends early
        print(f'tuner: {exc}; {_saved(options, "once the worker sets answer again")}',
              file=sys.stderr)
        return 1
    except TunerError as exc:  # no feasible candidate, settings the sets refused
        print(f'tuner: {exc}', file=sys.stderr)
        return 1
    except WriteFailed as exc:  # a full disk: the last checkpoint written is whole
        print(f'tuner: error: {exc}; the tuning so far is in its last checkpoint (free space, '
              'then resume:=true)', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return _interrupted(options)
    except Exception:
        if stopped_by_signal():
            return _interrupted(options)
        raise
    finally:
        ignore_further_interrupts()
        for release in (spinner and spinner.shutdown, node and node.destroy_node):
            if release:
                release()
        rclpy.try_shutdown()


def check_outputs(options) -> None:
    """Refuse, before any work, every file the tuning would write that cannot be written or
    that holds what a user made earlier (BadInput naming it): ``output`` and its checkpoint
    unless ``resume`` or ``overwrite``, the bags unless ``resume`` and they are this tuning's
    (``qc_tuner.own_bags``)."""
    keep = options.resume or options.overwrite
    check_output(options.output, 'output', overwrite=keep,
                 how_to_overwrite='overwrite:=true (resume:=true continues its checkpoint)')
    checkpoint = options.checkpoint
    if os.path.exists(checkpoint) and not keep and not os.path.isdir(checkpoint):
        raise BadInput(f'checkpoint {checkpoint!r} of an earlier tuning exists: continue it '
                       'with resume:=true, or start afresh with overwrite:=true')
    check_output(checkpoint, 'checkpoint', overwrite=True)
    for plot in ('pareto_plot', 'linear_plot'):
        if getattr(options, plot) and (plot != 'pareto_plot' or options.pareto_points):
            check_output(getattr(options, plot), plot, overwrite=keep,
                         how_to_overwrite='overwrite:=true')
    if options.record_best:
        replaced = check_tuning_bags(options)
        if options.best_episode_bag not in replaced:
            check_output(options.best_episode_bag, 'best_episode_bag', directory=True)
        if options.validation_seeds and options.backend != 'offline' \
                and options.validation_bag not in replaced:
            check_output(options.validation_bag, 'validation_bag', directory=True)


def _saved(options, when: str = '') -> str:
    """Where the tuning so far is and the command that continues it, or that nothing is."""
    checkpoint = options.checkpoint if options is not None else ''
    if checkpoint and os.path.isfile(checkpoint):
        return (f'the tuning so far is saved in {checkpoint}: continue it with -p '
                f'output:={options.output} -p resume:=true' + (f' {when}' if when else ''))
    return 'nothing was saved yet (it ended before the first checkpoint)'


def _interrupted(options) -> int:
    """Exit status of a tuning stopped by SIGINT or SIGTERM: 0 once it has saved a checkpoint
    (it says how to go on), 130 before."""
    checkpoint = options.checkpoint if options is not None else ''
    if checkpoint and os.path.isfile(checkpoint):
        print(f'tuner: interrupted; {_saved(options)}', file=sys.stderr)
        return 0
    print('tuner: interrupted before the first checkpoint', file=sys.stderr)
    return 130


if __name__ == '__main__':
    raise SystemExit(main())
