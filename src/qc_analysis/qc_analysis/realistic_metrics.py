"""Figures of the parts of a run an ideal model leaves out: the force the actuator really applied
beside the one commanded, the time the wheel spent off the ground, and how far the controller's
state estimate was from the true state (ROS-free).

The estimate is compared in deflection coordinates, the states it can observe: an estimator fed
by accelerometers and a travel sensor cannot know absolute heights, so it estimates heights above
the road under the wheel (see ``RecordedEpisode.estimate_positions``).
"""

from dataclasses import dataclass
import math

import numpy as np

from qc_analysis.ride_metrics import peak_force
from qc_model.conventions import StateConvention, state_vector

__all__ = ['ESTIMATED_STATES', 'RealisticMetrics', 'deflection_states', 'estimation_errors',
           'realistic_metrics', 'rms_force']

# (key, name, unit, scale to the unit from SI): the states the estimate is judged on, in the
# column order of deflection_states
ESTIMATED_STATES = (('travel', 'z1 - z2', 'mm', 1e3), ('body_rate', "z1'", 'mm/s', 1e3),
                    ('tire_deflection', 'z2 - zr', 'mm', 1e3), ('wheel_rate', "z2'", 'mm/s', 1e3))


def rms_force(force) -> float:
    """RMS [N] of the known (finite) forces; NaN if none is known."""
    force = np.asarray(force, dtype=float)
    known = force[np.isfinite(force)]
    return float(np.sqrt(np.mean(np.square(known)))) if known.size else math.nan


def deflection_states(positions, velocities) -> np.ndarray:
    """``(n, 4)``: z1 - z2 [m], z1' [m/s], z2 - zr [m], z2' [m/s] of a ``state`` record's
    positions and velocities (each ``(n, 3)``), by the controller's own transform
    (``qc_model.conventions.state_vector``). A ``state_estimate`` record gives its estimate the
    same way: its positions are heights above the road and its road field 0."""
    p, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    return np.column_stack(state_vector(StateConvention.DEFLECTION, p.T, v.T))


def estimation_errors(truth, estimate):
    """``(rms, share)``, each ``(4,)``: the RMS of ``estimate - truth`` (both ``(n, 4)``, as
    ``deflection_states``) over the samples where both are finite, in SI units, and that
    RMS over the true state's range (max - min of its finite samples), NaN where the range is 0
    or nothing is known."""
    truth, estimate = np.asarray(truth, dtype=float), np.asarray(estimate, dtype=float)
    rms, share = np.full(4, math.nan), np.full(4, math.nan)
    for i in range(4):
        known = np.isfinite(truth[:, i]) & np.isfinite(estimate[:, i])
        if known.any():
            rms[i] = np.sqrt(np.mean(np.square(estimate[known, i] - truth[known, i])))
        finite = truth[np.isfinite(truth[:, i]), i]
        span = float(np.ptp(finite)) if finite.size else 0.0
        if span > 0.0:
            share[i] = rms[i] / span
    return rms, share


@dataclass(frozen=True)
class RealisticMetrics:
    """Actuator, wheel and estimator figures of one run, over the whole record.

    Attributes
    ----------
    peak_force, rms_force : float
        Largest |u| and RMS of the commanded force [N] (NaN if none was recorded).
    peak_applied_force, rms_applied_force : float
        The same of the force the actuator applied [N] (NaN if not recorded).
    time_airborne : float
        How long the wheel was off the ground [s] (NaN if not reported).
    estimation_error_rms : ndarray, shape (4,) or None
        RMS of the estimate's error in each of ESTIMATED_STATES (SI units: m, m/s, m, m/s);
        None if the controller used no estimate.
    estimation_error_share : ndarray, shape (4,) or None
        Each of those over the true state's range over the run (a fraction).
    """

    peak_force: float
    rms_force: float
    peak_applied_force: float
    rms_applied_force: float
    time_airborne: float
    estimation_error_rms: object = None
    estimation_error_share: object = None

    @property
    def recorded(self) -> bool:
        """Whether the run has any of what an ideal run lacks: an applied force, a reported
        time airborne or a state estimate (the commanded force every run has)."""
        return (math.isfinite(self.peak_applied_force) or math.isfinite(self.time_airborne)
                or self.estimation_error_rms is not None)


def realistic_metrics(force, applied_force=None, time_airborne=None, positions=None,
                      velocities=None, estimate_positions=None,
                      estimate_velocities=None) -> RealisticMetrics:
    """Figures of a run: ``force`` and ``applied_force`` ``(n,)`` [N] (NaN where not known;
    None: not recorded), ``time_airborne`` [s] (None: not known), and the true state
    (``positions``, ``velocities``, ``(n, 3)`` as recorded on ``state``) with the estimate of it
    (``estimate_positions``, ``estimate_velocities``, ``(n, 3)`` as recorded on
    ``state_estimate``; None: no estimate)."""
    applied = () if applied_force is None else applied_force
    error_rms = error_share = None
    if estimate_positions is not None and estimate_velocities is not None:
        error_rms, error_share = estimation_errors(
            deflection_states(positions, velocities),
            deflection_states(estimate_positions, estimate_velocities))
    return RealisticMetrics(
        peak_force=peak_force(force), rms_force=rms_force(force),
        peak_applied_force=peak_force(applied), rms_applied_force=rms_force(applied),
        time_airborne=math.nan if time_airborne is None else float(time_airborne),
        estimation_error_rms=error_rms, estimation_error_share=error_share)
