"""What one tuning episode is: car, road, sample time, length, state convention, ITSE signal.

The same ``EpisodeSpec`` sets up the node sets of the middleware backend (``node_parameters``)
and drives the offline backend, so both run the same episode.
"""

from dataclasses import asdict, dataclass, field

from qc_analysis.itse import check_signal
from qc_model.choices import not_allowed
from qc_model.conventions import CONVENTIONS
from qc_model.ranges import DIVERGENCE_LIMIT_RANGE, TUNING_DURATION_RANGE, check_dt, check_range
from qc_model.vehicle import PRESETS, VehicleParameters, vehicle_preset
from qc_road.profiles import RoadProfile

__all__ = ['EpisodeSpec']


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
    """

    vehicle_preset: str = 'table1'
    vehicle: VehicleParameters = None
    road: RoadProfile = field(default_factory=RoadProfile)
    dt: float = 0.004
    duration: float = 3.0
    state_convention: str = 'absolute'
    itse_signal: str = 'z1-zr'
    divergence_limit: float = 10.0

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
        reason = (check_dt(self.dt)
                  or check_range('duration', self.duration, TUNING_DURATION_RANGE)
                  or check_range('divergence_limit', self.divergence_limit,
                                 DIVERGENCE_LIMIT_RANGE))
        if reason:
            raise ValueError(reason)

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
        return {
            'road': asdict(self.road),
            'plant': {'vehicle': self.vehicle_preset, **vehicle, 'dt': self.dt,
                      'duration': self.duration, 'divergence_limit': self.divergence_limit},
            # lqr_r = 0: the tuner's gains are used as given, never redesigned
            'controller': {'state_convention': self.state_convention, 'lqr_r': 0.0},
        }

    def to_dict(self) -> dict:
        """Plain values for a result file: every parameter of the episode."""
        return {'road': asdict(self.road), 'dt': self.dt, 'duration': self.duration,
                'steps': self.steps, 'state_convention': self.state_convention,
                'itse_signal': self.itse_signal, 'divergence_limit': self.divergence_limit,
                'vehicle': self.vehicle_preset, 'vehicle_parameters': asdict(self.vehicle)}
