"""What one tuning episode is: car, road, sample time, length, state convention, ITSE signal.

The same ``EpisodeSpec`` sets up the node sets of the middleware backend (``node_parameters``)
and drives the offline backend, so both run the same episode.
"""

from dataclasses import asdict, dataclass, field

from qc_analysis.itse import check_signal
from qc_controller.estimator import DEFAULT_ROAD_CORNER
from qc_controller.lqg import (
    DEFAULT_PROCESS_NOISE,
    DEFAULT_SENSOR_NOISE,
    STATE_SOURCES,
    check_state_source,
)
from qc_model.choices import not_allowed
from qc_model.conventions import CONVENTIONS
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.ranges import (
    DIVERGENCE_LIMIT_RANGE,
    NOISE_SEED_RANGE,
    PROCESS_NOISE_RANGE,
    ROAD_CORNER_RANGE,
    TUNING_DURATION_RANGE,
    TUNING_STEPS_MAX,
    check_channels,
    check_dt,
    check_range,
)
from qc_model.vehicle import PRESETS, VehicleParameters, vehicle_preset
from qc_plant.sensors import check_noise
from qc_road.profiles import RoadProfile

__all__ = ['EpisodeSpec', 'RealisticSettings']



@dataclass(frozen=True)
class RealisticSettings:
    """The realistic car of an episode: the plant's actuator, tyre and sensor options and the
    controller's state source with its filter's noise model (the plant's and controller's
    parameters of the same names; all off by default).

    Attributes
    ----------
    actuator : ActuatorTyreOptions
        ``force_limit`` [N], ``actuator_time_constant`` [s], ``tire_lift_off``, ``actuator``
        and its ``damping_range`` [N s/m].
    noise_std, noise_bias : tuple
        Sensor noise std and bias per ``sensors`` channel [m/s^2, m/s^2, m].
    noise_seed : int
        Seed of each episode's sensor noise (one seed: every candidate sees the same noise).
    state_source : str
        ``state`` (the exact state) or ``estimator`` (a Kalman filter on the sensors).
    process_noise : float
        The filter's white road-rate intensity [m^2/s].
    sensor_noise : tuple
        The filter's sensor noise std per channel.
    road_corner_frequency : float
        The filter's road model corner [rad/s].
    lookahead_time : float
        The road the plant shows ahead of the wheel [s] (``road_lookahead``); 0: none.
    """

    actuator: ActuatorTyreOptions = ActuatorTyreOptions()
    noise_std: tuple = (0.0, 0.0, 0.0)
    noise_bias: tuple = (0.0, 0.0, 0.0)
    noise_seed: int = 0
    state_source: str = 'state'
    process_noise: float = DEFAULT_PROCESS_NOISE
    sensor_noise: tuple = DEFAULT_SENSOR_NOISE
    road_corner_frequency: float = DEFAULT_ROAD_CORNER
    lookahead_time: float = 0.0

    def __post_init__(self):
        # named as the tuner's parameters are, so a refusal says what to change
        reason = (check_noise('plant.noise_std', self.noise_std, non_negative=True)
                  or check_noise('plant.noise_bias', self.noise_bias, non_negative=False)
                  or check_range('plant.noise_seed', self.noise_seed, NOISE_SEED_RANGE)
                  or (not_allowed('controller.state_source', self.state_source, STATE_SOURCES)
                      if self.state_source not in STATE_SOURCES else '')
                  or check_range('controller.process_noise', self.process_noise,
                                 PROCESS_NOISE_RANGE)
                  or check_channels('controller.sensor_noise', self.sensor_noise, 0.0,
                                    strict=True)
                  or check_range('controller.road_corner_frequency',
                                 self.road_corner_frequency, ROAD_CORNER_RANGE)
                  or check_range('plant.lookahead_time', self.lookahead_time, (0.0, 60.0)))
        if reason:
            raise ValueError(reason)

    @property
    def ideal(self) -> bool:
        """True for the ideal car on its exact state (what the offline backend runs)."""
        return (not self.actuator.enabled and not any(self.noise_std) and not any(self.noise_bias)
                and self.state_source == 'state')

    @property
    def modelled_offline(self) -> bool:
        """True if the offline backend runs this car as the plant does: any actuator and tyre
        options and look-ahead, but no sensor noise and the exact state (no estimator)."""
        return (not any(self.noise_std) and not any(self.noise_bias)
                and self.state_source == 'state')

    def node_parameters(self) -> dict:
        """``{'plant': {...}, 'controller': {...}}`` parameters that set this car up."""
        return {
            'plant': {**self.actuator.parameters(), 'noise_std': list(self.noise_std),
                      'noise_bias': list(self.noise_bias), 'noise_seed': self.noise_seed,
                      'lookahead_time': self.lookahead_time},
            'controller': {'state_source': self.state_source,
                           'process_noise': self.process_noise,
                           'sensor_noise': list(self.sensor_noise),
                           'road_corner_frequency': self.road_corner_frequency},
        }


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode as the plant runs it (contract sections 3-7).

    Attributes
    ----------
    vehicle_preset : str
        The plant's ``vehicle`` preset; ``vehicle`` holds its values (with any overrides).
    road : RoadProfile
        The road the wheel drives over.
    dt : float
        Sample time [s], a whole number of nanoseconds.
    duration : float
        Episode length [s] (> 0: a tuning episode ends).
    state_convention : str
        What the gains multiply (``absolute`` or ``deflection``).
    itse_signal : str
        The error ``e`` in ITSE (``qc_analysis.itse.ITSE_SIGNALS``).
    divergence_limit : float
        Largest ``|x_i|`` before the plant ends the episode as diverged [m, m/s].
    realistic : RealisticSettings
        Actuator, tyre, sensors and state estimator (ideal by default).
    car : str
        The car's name among the tuning's ``cars`` ('' for a tuning of one car).
    """

    vehicle_preset: str = 'table1'
    vehicle: VehicleParameters = None
    road: RoadProfile = field(default_factory=RoadProfile)
    dt: float = 0.004
    duration: float = 3.0
    state_convention: str = 'absolute'
    itse_signal: str = 'z1-zr'
    divergence_limit: float = 10.0
    realistic: RealisticSettings = RealisticSettings()
    car: str = ''

    def __post_init__(self):
        if self.vehicle_preset not in PRESETS:
            raise ValueError(not_allowed('vehicle', self.vehicle_preset, sorted(PRESETS)))
        if self.vehicle is None:
            object.__setattr__(self, 'vehicle', vehicle_preset(self.vehicle_preset))
        if self.state_convention not in CONVENTIONS:
            raise ValueError(not_allowed('state_convention', self.state_convention,
                                         CONVENTIONS))
        reason = check_signal(self.itse_signal)
        if reason:
            raise ValueError(reason)
        reason = check_state_source(self.realistic.state_source, self.state_convention,
                                    'controller.')
        if not reason and self.realistic.state_source == 'estimator' \
                and self.vehicle != vehicle_preset(self.vehicle_preset):
            reason = ("controller.state_source = 'estimator' designs its filter for the "
                      f'controller\'s vehicle preset {self.vehicle_preset!r}; the physical '
                      'overrides the plant runs with are not known to it (set them back to -1)')
        if reason:
            raise ValueError(reason)
        reason = (check_dt(self.dt)
                  or check_range('duration', self.duration, TUNING_DURATION_RANGE)
                  or check_range('divergence_limit', self.divergence_limit,
                                 DIVERGENCE_LIMIT_RANGE))
        if not reason and self.steps > TUNING_STEPS_MAX:
            reason = (f'duration = {self.duration:g} s at dt = {self.dt:g} s is {self.steps:,} '
                      f'steps; a tuning episode has at most {TUNING_STEPS_MAX:,} (its '
                      'trajectory is kept in memory): shorten duration or lengthen dt')
        if reason:
            raise ValueError(reason)

    @property
    def label(self) -> str:
        """How results name this episode's road: its profile, with ``@<car>`` when the
        tuning has several cars."""
        return self.road.profile + (f'@{self.car}' if self.car else '')

    @property
    def dt_ns(self) -> int:
        return round(self.dt * 1e9)

    @property
    def steps(self) -> int:
        """Integration steps per episode, as the plant counts them."""
        return max(1, round(self.duration / (self.dt_ns * 1e-9)))

    def node_parameters(self) -> dict:
        """``{node: {parameter: value}}`` that make a node set run this episode."""
        vehicle = {name: float(value) for name, value in asdict(self.vehicle).items()
                   if name != 'actuator_on_unsprung'}
        realistic = self.realistic.node_parameters()
        return {
            'road': asdict(self.road),
            'plant': {'vehicle': self.vehicle_preset, **vehicle, 'dt': self.dt,
                      'duration': self.duration, 'divergence_limit': self.divergence_limit,
                      **realistic['plant']},
            # lqr_r = 0: the tuner's gains are used as given, never redesigned; u = -K x
            # unless a candidate sets another law
            'controller': {'state_convention': self.state_convention, 'lqr_r': 0.0,
                           'law': 'state_feedback',
                           'vehicle': self.vehicle_preset, **realistic['controller']},
        }

    def to_dict(self) -> dict:
        """Plain values for a result file: every parameter of the episode."""
        return {'road': asdict(self.road), 'dt': self.dt, 'duration': self.duration,
                'steps': self.steps, 'state_convention': self.state_convention,
                'itse_signal': self.itse_signal, 'divergence_limit': self.divergence_limit,
                'vehicle': self.vehicle_preset, 'vehicle_parameters': asdict(self.vehicle),
                **self.realistic.node_parameters()}
