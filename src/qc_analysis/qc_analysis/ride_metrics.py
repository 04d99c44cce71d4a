"""Ride comfort and road holding of a quarter-car run: ISO 2631-1 weighted acceleration, VDV,
suspension travel and dynamic tyre load (ROS-free).

Written here because no well-kept Python library implements the ISO 2631-1 weighting filters;
the weighting's analogue transfer function is discretised by scipy (first-order hold), so it is
exact for an acceleration that varies linearly between samples.
"""

from dataclasses import dataclass
import math

import numpy as np

from qc_model.semi_active import damping_sequence

__all__ = ['RideMetrics', 'acting_force', 'actuator_energy', 'body_acceleration',
           'dynamic_tire_load',
           'peak_force', 'ride_metrics', 'rms', 'static_tire_load', 'vibration_dose_value',
           'wk_transfer_function', 'wk_weighted']


# ISO 2631-1:1997 Annex A, Table A.2, weighting Wk (vertical whole-body vibration, seated):
# band limits f1, f2 [Hz] (Q = 1/sqrt 2), a-v transition f3, f4, Q4, upward step f5, Q5, f6, Q6.
_WK = dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)


def wk_transfer_function():
    """``(num, den)``: polynomial coefficients in s (highest power first) of ISO 2631-1's Wk,
    the product of the band limitation (high- and low-pass), the acceleration-velocity
    transition and the upward step."""
    w = {k: 2.0 * math.pi * v for k, v in _WK.items() if k.startswith('f')}
    q1 = 1.0 / math.sqrt(2.0)
    high_pass = ([1.0, 0.0, 0.0], [1.0, w['f1'] / q1, w['f1'] ** 2])
    low_pass = ([w['f2'] ** 2], [1.0, w['f2'] / q1, w['f2'] ** 2])
    transition = ([w['f4'] ** 2 / w['f3'], w['f4'] ** 2],
                  [1.0, w['f4'] / _WK['q4'], w['f4'] ** 2])
    upward_step = ([1.0, w['f5'] / _WK['q5'], w['f5'] ** 2],
                   [1.0, w['f6'] / _WK['q6'], w['f6'] ** 2])
    num, den = np.array([1.0]), np.array([1.0])
    for b, a in (high_pass, low_pass, transition, upward_step):
        num, den = np.polymul(num, b), np.polymul(den, a)
    return num, den


def _scipy_signal():
    # imported when first used: it costs 0.3 s of CPU, paid by every tuner start, most of
    # which never score a ride or refuse their parameters before any work
    from scipy import signal
    return signal


def wk_weighted(acceleration, dt: float, axis: int = 0) -> np.ndarray:
    """The Wk-weighted acceleration [m/s^2] of ``acceleration`` sampled every ``dt`` [s] along
    ``axis`` (time), filtered from rest."""
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f'dt = {dt!r} s must be a finite number > 0')
    signal = _scipy_signal()
    num, den = wk_transfer_function()
    num_d, den_d, _ = signal.cont2discrete((num, den), dt, method='foh')
    return signal.lfilter(np.ravel(num_d), den_d, np.asarray(acceleration, dtype=float),
                          axis=axis)


def vibration_dose_value(weighted_acceleration, dt: float, axis=None):
    """VDV [m/s^1.75]: the fourth root of the time integral of the weighted acceleration's
    fourth power (ISO 2631-1, 6.3.2); a float, or an array over episodes along ``axis``."""
    a = np.asarray(weighted_acceleration, dtype=float)
    value = (np.sum(a ** 4, axis=axis) * dt) ** 0.25
    return float(value) if axis is None else value


def rms(values, axis=None):
    """Root mean square of ``values`` (along ``axis``: an array over episodes); NaN of
    none."""
    values = np.asarray(values, dtype=float)
    if axis is None:
        return float(np.sqrt(np.mean(np.square(values)))) if values.size else math.nan
    return np.sqrt(np.mean(np.square(values), axis=axis))


def body_acceleration(vehicle, positions, velocities, force) -> np.ndarray:
    """z1'' [m/s^2] at each sample, from eq. 4 with the force applied from that sample on.

    ``positions``, ``velocities``: ``(n, 3)`` (or ``(n, 3, p)`` for p episodes at once) arrays
    of z1, z2, zr and their rates; ``force``: ``(n,)`` (or ``(n, p)``) [N]."""
    p, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    travel, travel_rate = p[:, 0] - p[:, 1], v[:, 0] - v[:, 1]
    return (-vehicle.suspension_stiffness * travel - vehicle.suspension_damping * travel_rate
            + np.asarray(force, dtype=float)) / vehicle.sprung_mass


def dynamic_tire_load(vehicle, positions, velocities, lift_off: bool = False) -> np.ndarray:
    """The tyre's force on the road beyond the static load [N] (positive: pressing harder),
    ``-(k2 (z2 - zr) + b2 (z2' - zr'))`` at each sample (shapes as ``body_acceleration``). With
    ``lift_off`` (the plant's ``tire_lift_off``) the tyre cannot pull: never below minus the
    static load."""
    p, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    load = -(vehicle.tire_stiffness * (p[:, 1] - p[:, 2])
             + vehicle.tire_damping * (v[:, 1] - v[:, 2]))
    return np.maximum(load, -static_tire_load(vehicle)) if lift_off else load


def acting_force(command, dt: float, options=None, vehicle=None,
                 travel_rate=None) -> np.ndarray:
    """The force on the car from each state on [N], from the controller's ``command`` ``(n,)``
    or ``(n, p)`` and the plant's ``ActuatorTyreOptions`` (None: the ideal actuator): the
    command clipped to the force limit, and with a lag of time constant tau its exact response
    at the samples, ``f_{k+1} = e^{-dt/tau} f_k + (1 - e^{-dt/tau}) c_k``, ``f_0 = 0`` (the
    lag's force is continuous, so its value at t_k acts from t_k on).

    With the semi-active damper (which needs ``vehicle`` and ``travel_rate``, z1' - z2' at each
    state [m/s]) it is what the damper adds to the car's own ``b1``, ``-(c_k - b1) v_k``, with
    ``c_k`` as the plant sets it (``qc_model.semi_active.damping_sequence``), so that eq. 4 with
    ``b1`` gives the body's acceleration from each state on."""
    command = np.asarray(command, dtype=float)
    if options is not None and options.semi_active:
        b1 = vehicle.suspension_damping
        wanted = (np.clip(command, -options.force_limit, options.force_limit)
                  if options.force_limit else command)
        damping = damping_sequence(wanted, travel_rate, options.damping_range, dt,
                                   options.actuator_time_constant, b1)
        return -(damping - b1) * np.asarray(travel_rate, dtype=float)
    if options is None or not (options.force_limit or options.actuator_time_constant):
        return command
    clipped = (np.clip(command, -options.force_limit, options.force_limit)
               if options.force_limit else command)
    if not options.actuator_time_constant:
        return clipped
    decay = math.exp(-dt / options.actuator_time_constant)
    # f_k = decay f_{k-1} + (1 - decay) c_{k-1}: a one-pole filter of the command, delayed
    return _scipy_signal().lfilter([0.0, 1.0 - decay], [1.0, -decay], np.nan_to_num(clipped),
                                   axis=0)


def actuator_energy(acting, travel_rate, dt: float, vehicle, options=None, axis=0):
    """Energy [J] the actuator used (a force actuator: the work of its force, either way, as
    an actuator without recuperation spends it) or the controllable damper dissipated, over the
    run: ``sum_k |F_k v_k| dt`` over the steps, ``F_k`` the force from state k on (the damper's
    whole ``-c_k v_k``; ``acting`` as ``acting_force`` gives it), ``v_k = z1' - z2'`` [m/s]."""
    rate = np.asarray(travel_rate, dtype=float)
    force = np.asarray(acting, dtype=float)
    if options is not None and options.semi_active:
        force = force - vehicle.suspension_damping * rate
    power = np.abs(force * rate)
    return np.sum(np.take(power, range(power.shape[axis] - 1), axis=axis), axis=axis) * dt


def peak_force(force) -> float:
    """Largest |u| [N] of the known (finite) forces; NaN if none is known."""
    force = np.asarray(force, dtype=float)
    known = force[np.isfinite(force)]
    return float(np.max(np.abs(known))) if known.size else math.nan


def static_tire_load(vehicle) -> float:
    """The tyre's load on the road at rest, ``(M1 + M2) g`` [N]."""
    return vehicle.static_tire_load


@dataclass(frozen=True)
class RideMetrics:
    """Ride figures of one run, over the whole record.

    Attributes
    ----------
    rms_body_acceleration : float
        RMS of z1'' [m/s^2].
    rms_weighted_acceleration : float
        RMS of the ISO 2631-1 Wk-weighted z1'' [m/s^2].
    vdv : float
        Vibration dose value of the Wk-weighted z1'' [m/s^1.75].
    rms_suspension_travel : float
        RMS of z1 - z2 [m].
    rms_dynamic_tire_load : float
        RMS of the dynamic tyre load [N].
    dynamic_tire_load_share : float
        That RMS over the static tyre load (M1 + M2) g.
    peak_force : float
        Largest |u| [N] (NaN if no force was recorded).
    """

    rms_body_acceleration: float
    rms_weighted_acceleration: float
    vdv: float
    rms_suspension_travel: float
    rms_dynamic_tire_load: float
    dynamic_tire_load_share: float
    peak_force: float


def ride_metrics(vehicle, dt: float, positions, velocities, force, options=None) -> RideMetrics:
    """Ride figures of a run sampled every ``dt`` [s] on ``vehicle`` (VehicleParameters).

    ``positions``, ``velocities``: ``(n, 3)`` arrays of z1, z2, zr and their rates; ``force``:
    ``(n,)`` the controller's command [N], NaN where not known (taken as 0); ``options``: the
    plant's ``ActuatorTyreOptions`` (None: ideal): the body moves under the force the actuator
    applied (``acting_force``), the tyre cannot pull with lift-off, and ``peak_force`` is the
    command's.
    """
    force = np.asarray(force, dtype=float)
    known = np.isfinite(force)
    rates = np.asarray(velocities, dtype=float)
    acting = acting_force(np.where(known, force, 0.0), dt, options, vehicle,
                          rates[:, 0] - rates[:, 1])
    acceleration = body_acceleration(vehicle, positions, velocities, acting)
    weighted = wk_weighted(acceleration, dt)
    tire_load = dynamic_tire_load(vehicle, positions, velocities,
                                  bool(options and options.tire_lift_off))
    static_load = static_tire_load(vehicle)
    p = np.asarray(positions, dtype=float)
    return RideMetrics(
        rms_body_acceleration=rms(acceleration),
        rms_weighted_acceleration=rms(weighted),
        vdv=vibration_dose_value(weighted, dt),
        rms_suspension_travel=rms(p[:, 0] - p[:, 1]),
        rms_dynamic_tire_load=rms(tire_load),
        dynamic_tire_load_share=rms(tire_load) / static_load,
        peak_force=peak_force(force))
