"""What a tuning minimises: the paper's ITSE, or ride comfort and road holding, under hard limits
(ROS-free).

Every cost comes from an episode's states and forces, by ``episode_metrics``, whoever ran the
episode: the middleware backend from what it received, the offline backend from its own
simulation (many episodes at once: arrays with a trailing episode axis). So both give the same
cost to rounding.

``itse``: ``ITSE = integral of t e^2 dt`` of the episode's ITSE signal (the paper).
``ride``: ISO 2631-1 Wk-weighted RMS body acceleration over the passive car's on the same road,
plus ``road_holding_weight`` times the RMS dynamic tyre load over the passive car's.

Hard limits (0 or False: none): ``travel_limit`` [m] on the peak suspension travel
``|z1 - z2|``, ``force_limit`` [N] on the peak ``|u|``, and ``no_lift_off`` (the tyre never
pulls: the dynamic load never takes away more than the static load). A candidate that breaks a
limit costs ``PENALTY_BASE * (1 + violation)``, where ``violation`` adds how far it breaks each
limit, relative to the limit: more than any feasible candidate (whose cost is kept below
``PENALTY_BASE``), and graded, so the swarm can find its way back.
"""

from dataclasses import asdict, dataclass
import math

import numpy as np

from qc_analysis.itse import error_signal, itse
from qc_analysis.ride_metrics import (
    acting_force,
    actuator_energy,
    body_acceleration,
    dynamic_tire_load,
    rms,
    static_tire_load,
    vibration_dose_value,
    wk_weighted,
)
from qc_common.episode import Outcome
from qc_common.written import written
from qc_model.choices import not_allowed
from qc_model.conventions import parse_convention, state_vector
from qc_tuner.cars import CAR_COSTS, combined

__all__ = ['METRICS', 'OBJECTIVES', 'Objective', 'PENALTY_BASE', 'episode_metrics',
           'received_metrics', 'within_limits']

OBJECTIVES = ('itse', 'ride')
PENALTY_BASE = 1e12
"""The cost of breaking a limit by nothing; feasible costs are capped just below it."""
METRICS = ('itse', 'wk_rms', 'vdv', 'travel_peak', 'travel_rms', 'tyre_load_rms_ratio',
           'tyre_load_peak_ratio', 'force_peak', 'lift_off_ratio', 'actuator_energy')
"""What ``episode_metrics`` returns: ITSE [m^2 s^2 for a height signal], Wk-weighted RMS body
acceleration [m/s^2], its VDV [m/s^1.75], peak and RMS suspension travel [m], RMS and peak
dynamic tyre load over the static load, peak |u| [N], and the largest share of the static load
the dynamic load takes away (above 1: the wheel left the road), and the energy the actuator
used or the semi-active damper dissipated [J] (``qc_analysis.ride_metrics.actuator_energy``)."""


def _relative(value, passive: float):
    """``value / passive``; where the passive car does not move (a flat road: 0), a design
    that does not either rides as it (1) and one that moves is self-excited (+inf)."""
    value = np.asarray(value, dtype=float)
    if passive != 0.0:
        return value / passive
    return np.where(value == 0.0, 1.0, math.inf)


def within_limits(mean_cost: float, roads: int = 1) -> bool:
    """True if ``mean_cost``, the mean of ``Objective.cost`` over ``roads`` roads, is that of
    a candidate within the limits on every road: a limit broken on one road costs at least
    PENALTY_BASE there, so at least PENALTY_BASE / roads in the mean, while a feasible
    candidate's mean is the objective's value, far below."""
    return math.isfinite(mean_cost) and mean_cost < PENALTY_BASE / max(1, roads)


def divergence_contradicted(spec, result) -> str:
    """'' unless ``result`` (``qc_client.sil_client.EpisodeResult``) is reported diverged
    while its data says otherwise: every state of the whole episode arrived and none left
    ``spec``'s divergence limit (a plant that diverges ends early, at the state beyond it).
    Then why it is not believed."""
    if result.outcome is not Outcome.DIVERGED or len(result.time) < spec.steps + 1:
        return ''
    x = np.concatenate([result.positions[:, :2], result.velocities[:, :2]], axis=1)
    if not (np.isfinite(x).all() and np.abs(x).max() <= spec.divergence_limit):
        return ''
    return (f'its end report says diverged, but all its {len(result.time)} states stayed '
            f'within divergence_limit {spec.divergence_limit:g}: another node publishes '
            'episode_status')


def forces_not_from(spec, result, gains) -> str:
    """'' unless the forces of ``result`` (an episode of ``u = -K x`` with ``gains`` on
    ``spec``'s exact state) are not -K x of its states (to rounding): then what happened,
    for the log. Someone else set the controller's gains meanwhile, and the cost is not the
    candidate's. Not checked where x is not the state received (an estimator's) or a force
    did not come (NaN)."""
    if spec.realistic.state_source != 'state':
        return ''
    x = np.column_stack(state_vector(parse_convention(spec.state_convention),
                                     result.positions.T, result.velocities.T))
    expected = -(x @ np.asarray(gains, dtype=float))
    answered = np.isfinite(result.force)
    # the controller sums four products in its own order: a few ulps of the largest term
    scale = np.abs(x * np.asarray(gains, dtype=float)).max(axis=1)[answered]
    off = np.abs(result.force[answered] - expected[answered]) > 1e-9 * scale + 1e-12
    if not off.any():
        return ''
    first = int(np.flatnonzero(answered)[np.argmax(off)])
    return (f'{int(off.sum())} of its forces are not -K x of K = {written(list(gains))} '
            f'(the first at t = {result.time[first]:g} s: {result.force[first]:g} N, not '
            f'{expected[first]:g} N): another client set the controller\'s gains during it')


def received_metrics(spec, result) -> dict:
    """``episode_metrics`` of an episode of ``spec`` (an ``EpisodeSpec``) as received over DDS
    (``qc_client.sil_client.EpisodeResult``)."""
    return episode_metrics(spec.vehicle, spec.itse_signal, result.time, result.positions,
                           result.velocities, result.force, spec.realistic.actuator)


def episode_metrics(vehicle, itse_signal: str, time, positions, velocities, force,
                    options=None) -> dict:
    """Every metric of METRICS for one episode, or for p at once.

    Parameters
    ----------
    vehicle : VehicleParameters
        The car the episode ran with.
    itse_signal : str
        The error signal of the ITSE (``qc_analysis.itse.ITSE_SIGNALS``).
    time : ndarray, shape (n,)
        Sim time of each state [s], evenly spaced.
    positions, velocities : ndarray, shape (n, 3) or (n, 3, p)
        z1, z2, zr [m] and their rates [m/s].
    force : ndarray, shape (n,) or (n, p)
        The actuator force answered to each state [N] (the command).
    options : ActuatorTyreOptions, optional
        The plant's force limit, lag and lift-off (None: the ideal car): the body moves under
        the applied force (``qc_analysis.ride_metrics.acting_force``), the tyre cannot pull;
        ``force_peak`` stays the command's (the ``force_limit`` objective's).

    Returns
    -------
    dict
        ``{name: float}`` for one episode, ``{name: ndarray (p,)}`` for p.
    """
    time = np.asarray(time, dtype=float)
    p, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    force = np.asarray(force, dtype=float)
    dt = float(time[1] - time[0])
    lift_off = bool(options and options.tire_lift_off)
    with np.errstate(over='ignore', invalid='ignore'):
        error = error_signal(itse_signal, p[:, 0], p[:, 1], p[:, 2], v[:, 0])
        travel_rate = v[:, 0] - v[:, 1]
        acting = acting_force(force, dt, options, vehicle, travel_rate)
        weighted = wk_weighted(body_acceleration(vehicle, p, v, acting), dt, axis=0)
        static = static_tire_load(vehicle)
        # the linear tyre's load says how near the wheel came to leaving the road (above 1: it
        # did); with lift-off on, the tyre's real load is never below minus the static one
        linear_tyre = dynamic_tire_load(vehicle, p, v) / static
        tyre = dynamic_tire_load(vehicle, p, v, lift_off) / static
        travel = np.abs(p[:, 0] - p[:, 1])
        metrics = {
            'itse': itse(time, error, axis=0),
            'wk_rms': rms(weighted, axis=0),
            'vdv': vibration_dose_value(weighted, dt, axis=0),
            'travel_peak': np.max(travel, axis=0),
            'travel_rms': rms(travel, axis=0),
            'tyre_load_rms_ratio': rms(tyre, axis=0),
            'tyre_load_peak_ratio': np.max(np.abs(tyre), axis=0),
            'force_peak': np.max(np.abs(force), axis=0),
            'lift_off_ratio': np.max(-linear_tyre, axis=0),
            'actuator_energy': actuator_energy(acting, travel_rate, dt, vehicle, options),
        }
    if force.ndim == 1:
        return {name: float(value) for name, value in metrics.items()}
    return metrics


@dataclass(frozen=True)
class Objective:
    """The cost of a tuning (see the module docstring); ValueError names a bad value."""

    name: str = 'itse'
    road_holding_weight: float = 0.0
    travel_limit: float = 0.0
    force_limit: float = 0.0
    no_lift_off: bool = False
    car_cost: str = 'mean'   # ``qc_tuner.cars.CAR_COSTS``: over several cars, mean or worst

    def __post_init__(self):
        if self.name not in OBJECTIVES:
            raise ValueError(not_allowed('objective', self.name, OBJECTIVES))
        if self.car_cost not in CAR_COSTS:
            raise ValueError(not_allowed('car_cost', self.car_cost, CAR_COSTS))
        for field in ('road_holding_weight', 'travel_limit', 'force_limit'):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ValueError(f'{field} = {value!r} must be a finite number >= 0 '
                                 '(0: no limit)' if field != 'road_holding_weight' else
                                 f'{field} = {value!r} must be a finite number >= 0')
        if self.road_holding_weight > 0 and self.name != 'ride':
            raise ValueError(f'road_holding_weight = {self.road_holding_weight!r} needs '
                             "objective 'ride'")

    @property
    def needs_forces(self) -> bool:
        """True if the cost reads the actuator forces (``ride``, or a force limit); ITSE alone
        needs the states only."""
        return self.name == 'ride' or self.force_limit > 0

    def to_dict(self) -> dict:
        return {'objective': self.name, **{k: v for k, v in asdict(self).items()
                                            if k != 'name'}}

    def combined(self, costs: dict):
        """One cost of a candidate's (or candidates') ``{label: cost}`` on every car and
        road (``EpisodeSpec.label``): their mean, or the worst car's mean (``car_cost``)."""
        return combined(costs, self.car_cost)

    def violation(self, metrics: dict):
        """How far ``metrics`` break the limits (0: feasible), relative to each limit."""
        total = np.zeros_like(np.asarray(metrics['itse'], dtype=float))
        for limit, value in ((self.travel_limit, metrics['travel_peak']),
                             (self.force_limit, metrics['force_peak'])):
            if limit > 0:
                total = total + np.maximum(0.0, (np.asarray(value) - limit) / limit)
        if self.no_lift_off:
            total = total + np.maximum(0.0, np.asarray(metrics['lift_off_ratio']) - 1.0)
        return total

    def broken_limits(self, metrics: dict) -> list:
        """The names of the limits one episode's ``metrics`` break."""
        broken = [name for name, limit, value in (
            ('travel_limit', self.travel_limit, metrics['travel_peak']),
            ('force_limit', self.force_limit, metrics['force_peak'])) if 0 < limit < value]
        if self.no_lift_off and metrics['lift_off_ratio'] > 1.0:
            broken.append('no_lift_off')
        return broken

    def raw_cost(self, metrics: dict, passive: dict = None):
        """The objective's value for ``metrics`` (``episode_metrics``), limits aside;
        ``passive``: the passive car's metrics on the same road (needed by ``ride``)."""
        if self.name == 'itse':
            return np.asarray(metrics['itse'], dtype=float)
        if passive is None:
            raise ValueError("objective 'ride' needs the passive car's metrics")
        raw = _relative(metrics['wk_rms'], passive['wk_rms'])
        if self.road_holding_weight > 0:
            raw = raw + self.road_holding_weight * _relative(metrics['tyre_load_rms_ratio'],
                                                             passive['tyre_load_rms_ratio'])
        return raw

    def cost(self, metrics: dict, passive: dict = None):
        """The cost of episodes with ``metrics``: ``raw_cost`` if within the limits, else the
        graded penalty (see the module docstring). Non-finite metrics cost +inf."""
        raw = self.raw_cost(metrics, passive)
        violation = self.violation(metrics)
        feasible = np.minimum(raw, np.nextafter(PENALTY_BASE, 0.0))
        with np.errstate(over='ignore', invalid='ignore'):
            cost = np.where(violation > 0, PENALTY_BASE * (1.0 + violation), feasible)
        cost = np.where(np.isfinite(raw) & np.isfinite(violation), cost, math.inf)
        return float(cost) if cost.ndim == 0 else cost
