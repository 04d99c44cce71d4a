"""The figures of one recorded episode: the paper's time-response columns for each state signal,
ride metrics, closed-loop poles, and the actuator, wheel and estimator figures (ROS-free)."""

from dataclasses import dataclass

import numpy as np

from qc_analysis.realistic_metrics import realistic_metrics
from qc_analysis.response_metrics import response_metrics
from qc_analysis.ride_metrics import ride_metrics
from qc_model.conventions import design_model
from qc_model.model import quarter_car

__all__ = ['RunAnalysis', 'SIGNALS', 'analyse', 'signal_values']

# (name, unit, scale to the unit from SI): the signals of the paper's Tables 3-8, plus travel
SIGNALS = (('z1', 'mm', 1e3), ("z1'", 'mm/s', 1e3), ('z2', 'mm', 1e3), ("z2'", 'mm/s', 1e3),
           ('z1 - z2', 'mm', 1e3))


def signal_values(episode, name: str) -> np.ndarray:
    """Signal ``name`` (one of SIGNALS) of a RecordedEpisode, in SI units."""
    p, v = episode.positions, episode.velocities
    values = {'z1': p[:, 0], "z1'": v[:, 0], 'z2': p[:, 1], "z2'": v[:, 1],
              'z1 - z2': p[:, 0] - p[:, 1]}
    return values[name]


@dataclass(frozen=True)
class RunAnalysis:
    """What the report says of one episode.

    Attributes
    ----------
    episode : RecordedEpisode
    response : dict
        Signal name -> ResponseMetrics (SI units; times from the road event).
    ride : RideMetrics or None
        None if the bag does not say which car was simulated.
    poles : ndarray or None
        Closed-loop poles [1/s] from the recorded gains and car, None if either is missing.
    onset : float
        The road event's time [s] (0 if the road is not recorded).
    realistic : RealisticMetrics or None
        Commanded and applied force, time airborne and estimation error (``recorded`` False
        for a run with none of the last three).
    """

    episode: object
    response: dict
    ride: object
    poles: object
    onset: float
    realistic: object = None


def analyse(episode) -> RunAnalysis:
    """Figures of a RecordedEpisode with at least two states."""
    if episode.time.size < 2:
        raise ValueError(f'episode {episode.name!r} has {episode.time.size} states; '
                         'at least 2 are needed')
    road = episode.road
    onset = road.start_time if road is not None else 0.0
    settles = road.settles if road is not None else True
    if onset > episode.time[-1]:
        onset = 0.0  # the record ends before the road event
    response = {name: response_metrics(episode.time, signal_values(episode, name), onset,
                                       settles=settles)
                for name, _, _ in SIGNALS}
    vehicle = episode.vehicle
    ride = poles = None
    if vehicle is not None:
        ride = ride_metrics(vehicle, episode.dt, episode.positions, episode.velocities,
                            episode.force, episode.actuator_options)
        gains = episode.gains
        if gains is not None and gains.shape == (4,):
            model = design_model(quarter_car(vehicle), episode.state_convention)
            poles = model.closed_loop_poles(gains.reshape(1, 4))
    realistic = realistic_metrics(
        episode.force, episode.applied_force, episode.time_airborne, episode.positions,
        episode.velocities, episode.estimate_positions, episode.estimate_velocities)
    return RunAnalysis(episode, response, ride, poles, onset, realistic)
