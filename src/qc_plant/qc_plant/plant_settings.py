"""What the plant runs an episode with, read from its parameters (ROS-free)."""

from dataclasses import asdict, dataclass
import math

from qc_model.choices import not_allowed
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.model import ROAD_INPUTS
from qc_model.ranges import MIN_REAL_TIME_FACTOR, REAL_TIME_FACTOR_RANGE, check_dt
from qc_model.vehicle import PRESETS, VehicleParameters, vehicle_from_parameters
from qc_plant.sensors import check_noise

__all__ = ['PlantSettings', 'settings_from']


@dataclass(frozen=True)
class PlantSettings:
    """One episode's settings; the plant reads them from its parameters when an episode
    starts, so a change applies from the next episode.

    Attributes
    ----------
    vehicle : VehicleParameters
        The car, the preset with its overrides.
    preset : str
        The preset's name.
    dt, duration : float
        Sample time and episode length [s]; a duration of 0 runs until stopped.
    real_time_factor : float
        Sim seconds per wall second; 0 runs as fast as possible.
    input_timeout : float
        Wall time to wait for one step's force or road sample [s].
    divergence_limit : float
        Largest allowed ``|x_i|`` [m, m/s].
    autostart : bool
        Start the first episode once road and controller are connected.
    road_preview : int
        Road samples asked for ahead of the current step.
    road_input : str
        ``displacement`` or ``force`` (see ``qc_model.model.quarter_car``).
    road_force_gain : float
        Force per unit road signal with ``road_input`` force [N/unit].
    options : ActuatorTyreOptions
        Force limit, actuator lag and wheel lift-off (all off by default).
    noise_std, noise_bias : tuple
        Sensor noise std and bias per ``sensors`` channel [m/s^2, m/s^2, m].
    noise_seed : int
        Seed of each episode's sensor noise.
    lookahead_time : float
        Road shown ahead of the wheel on ``road_lookahead`` [s]; 0 = off.
    lookahead_noise_std : float
        Std of the noise on each look-ahead height [m].
    lookahead_noise_seed : int
        Seed of each episode's look-ahead noise.
    """

    vehicle: VehicleParameters
    preset: str
    dt: float
    duration: float
    real_time_factor: float
    input_timeout: float
    divergence_limit: float
    autostart: bool
    road_preview: int
    road_input: str
    road_force_gain: float
    options: ActuatorTyreOptions = ActuatorTyreOptions()
    noise_std: tuple = (0.0, 0.0, 0.0)
    noise_bias: tuple = (0.0, 0.0, 0.0)
    noise_seed: int = 0
    lookahead_time: float = 0.0
    lookahead_noise_std: float = 0.0
    lookahead_noise_seed: int = 0

    def realistic_text(self) -> str:
        """The realistic options that are on, in words ('' if none)."""
        parts = [self.options.describe()] if self.options.enabled else []
        if any(self.noise_std) or any(self.noise_bias):
            parts.append(f'sensor noise std {list(self.noise_std)}, bias '
                         f'{list(self.noise_bias)}, seed {self.noise_seed}')
        return ', '.join(parts)

    @property
    def lookahead_steps(self) -> int:
        """N: the road samples ahead of step k on ``road_lookahead`` (0: none)."""
        return round(self.lookahead_time / self.dt)

    def announced_car(self) -> dict:
        """The car as the plant announces it in an episode's start report
        (``qc_common.episode.EpisodeStarted.car``)."""
        options = self.options
        return {'vehicle': asdict(self.vehicle), **options.parameters(),
                'road_input': self.road_input, 'lookahead_steps': self.lookahead_steps}

    @property
    def steps(self):
        """Steps per episode, or None for an episode that runs until stopped."""
        return max(1, round(self.duration / self.dt)) if self.duration > 0 else None


def settings_from(values: dict) -> PlantSettings:
    """Build the settings from parameter values; ValueError names what is wrong."""
    if values['vehicle'] not in PRESETS:
        raise ValueError(not_allowed('vehicle', values['vehicle'], sorted(PRESETS)))
    if values['road_input'] not in ROAD_INPUTS:
        raise ValueError(not_allowed('road_input', values['road_input'], ROAD_INPUTS))
    reason = check_dt(values['dt'])
    if reason:
        raise ValueError(reason)
    if 0.0 < values['real_time_factor'] < MIN_REAL_TIME_FACTOR:
        raise ValueError(f"real_time_factor = {values['real_time_factor']!r} must be 0 (as fast "
                         f'as possible) or within [{MIN_REAL_TIME_FACTOR}, '
                         f'{REAL_TIME_FACTOR_RANGE[1]}]')
    reason = (check_noise('noise_std', values['noise_std'], non_negative=True)
              or check_noise('noise_bias', values['noise_bias'], non_negative=False))
    if reason:
        raise ValueError(reason)
    options = ActuatorTyreOptions.from_parameters(values)
    _check_lookahead(values)
    return PlantSettings(vehicle_from_parameters(values), values['vehicle'],
                         round(values['dt'] * 1e9) * 1e-9, values['duration'],
                         values['real_time_factor'], values['input_timeout'],
                         values['divergence_limit'], values['autostart'],
                         values['road_preview'], values['road_input'],
                         values['road_force_gain'], options,
                         tuple(float(v) for v in values['noise_std']),
                         tuple(float(v) for v in values['noise_bias']),
                         int(values['noise_seed']), float(values.get('lookahead_time', 0.0)),
                         float(values.get('lookahead_noise_std', 0.0)),
                         int(values.get('lookahead_noise_seed', 0)))


def _check_lookahead(values) -> None:
    lookahead, preview = values.get('lookahead_time', 0.0), values['road_preview']
    if not (math.isfinite(lookahead) and lookahead >= 0):
        raise ValueError(f'lookahead_time = {lookahead!r} must be a finite number of seconds '
                         '>= 0 (0 = off)')
    steps = round(lookahead / values['dt'])
    if steps > preview:
        raise ValueError(f'lookahead_time = {lookahead!r} s is {steps} samples of dt = '
                         f"{values['dt']!r} s, beyond road_preview = {preview}: at most "
                         f"{preview * values['dt']:g} s (or raise road_preview)")
    noise = values.get('lookahead_noise_std', 0.0)
    if not (math.isfinite(noise) and noise >= 0):
        raise ValueError(f'lookahead_noise_std = {noise!r} must be a finite number of metres '
                         '>= 0')
