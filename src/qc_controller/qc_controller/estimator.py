"""Steady-state Kalman filter of the quarter car's state from its sensors (LQR + this = LQG).

The sensors are the body and wheel accelerations and the suspension deflection
(``qc_model.conventions.SENSOR_NAMES``). The filter estimates in deflection coordinates
``x_d = [z1 - z2, z1', z2 - zr, z2']`` (suspension travel, body rate, tyre deflection, wheel
rate), where the road height drops out of the car's dynamics and the road enters only through
its rate. The model is the linear car under the applied force (the plant's ``actuator_applied``,
held over each step): with an actuator lag, or a wheel that lifts off the road, it is only
approximate and the covariances are no longer a prediction of the error.

Road model. The road is the standard time-domain ISO 8608 model, a first-order shaping filter
of white noise::

    zr' = -a zr + w,    E[w(t) w(t + s)] = W delta(s),

whose one-sided PSD over spatial frequency ``n`` [cycles/m] at speed ``v`` is
``W / (2 pi^2 v) / (n^2 + (a / (2 pi v))^2)``. With ``a = 2 pi n_min v`` and
``W = 2 pi^2 Gd(n0) n0^2 v`` (``qc_road.iso8608.road_rate_intensity``) that is
``Gd(n0) n0^2 / (n^2 + n_min^2)``: ISO 8608's ``Gd(n0) (n / n0)^-2`` above ``n_min``, levelling
off below it. The road height is thus a stationary random process of variance ``W / (2 a)``.

The plant steps exactly over ``dt``: over step k the force ``f_k`` is held and the road is linear,
``s_k = (zr_{k+1} - zr_k) / dt``, so in deflection coordinates::

    x_{k+1} = Phi x_k + Gamma_f f_k + Gamma_s s_k

The shaping filter discretised exactly is ``zr_{k+1} = alpha zr_k + w_k``, ``alpha = e^{-a dt}``,
with ``w_k`` white of variance ``q = W (1 - alpha^2) / (2 a)`` (the Ornstein-Uhlenbeck step), so
``s_k = ((alpha - 1) zr_k + w_k) / dt``. The sensors at ``t_k`` are ``z1''(t_k-)``, ``z2''(t_k-)``
(left limits: with the force and road rate of the step that just ended) and ``z1 - z2``, each
with white noise. The wheel acceleration sees ``s_{k-1}`` directly through the tyre damping, so
the filter's state is ``xi_k = [x_d(t_k), s_{k-1}, zr_k]``::

    xi_{k+1} = Phi_a xi_k + Gamma_a f_k + G_a w_k,   G_a = [Gamma_s / dt, 1 / dt, 1]
    y_k      = C_a xi_k + D_a f_{k-1} + v_k

``w_k`` (the road over step k) enters ``xi_{k+1}`` only, ``v_k`` and ``f_{k-1}`` are known or
independent of it, so process and sensor noise are uncorrelated and ``control.dlqe`` needs no
cross-covariance.

What the filter can and cannot know. No sensor changes when car and road move up together, so
absolute heights stay unobservable; ``zr_k`` is estimated only because the road model is
stationary (its height reverts to 0 with rate ``a``), and that estimate is a guess, not a
measurement: after a 0.1 m step in the road the filter's road height takes most of the step
(0.08 m), then decays back towards 0 (0.047 m 2 s later, undershooting to -0.017 m), while the
true road stays at its new height. The deflection states stay right throughout (they never
depended on the road height); the body, wheel and road rates share a small error while the road
estimate relaxes (the filter expects the car to follow a road it believes is settling back):
at most about 8 mm/s, some 5 s after the step, for the table1 car with class C noise at 20 m/s.
That common drift of the three rates, which no sensor sees and which a white road-rate model
left almost unobservable (a filter time constant of about 45 s), is now bounded by the road
model: the road height cannot wander, so neither can such a drift, and the filter forgets it in
seconds (a slowest time constant of about 8 s in the same case). On an ISO 8608 road the errors
of travel and tyre deflection are as predicted; those of the body and wheel rates are about
0.88 of their prediction in steady state, because the model's road has content below ``n_min``
that ISO 8608 roads do not. ``a > 0`` is required: with ``a = 0`` the road height is a random
walk that no sensor sees (a mode at 1 of ``Phi_a`` that ``C_a`` cannot observe), the pair is not
detectable and there is no steady-state filter.
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy.linalg import expm

from qc_controller.lqr import python_control
from qc_model.conventions import SENSOR_NAMES, deflection_coordinates
from qc_model.model import StateSpace, quarter_car
from qc_model.ranges import check_channels
from qc_model.vehicle import VehicleParameters
from qc_road.iso8608 import road_corner_frequency

__all__ = ['DEFAULT_ROAD_CORNER', 'EstimatorDesign', 'SteadyStateKalman', 'design_estimator',
           'estimate_fields']

DEFAULT_ROAD_CORNER = road_corner_frequency(20.0)
"""a [rad/s] of the road model: ISO 8608's ``n_min = 0.011`` cycles/m driven at 20 m/s
(``2 pi n_min v``, about 1.38 rad/s)."""

_STATES = 4      # x_d
_AUGMENTED = 6   # [x_d, s_{k-1}, zr_k]
_ROAD_RATE, _ROAD = 4, 5        # indices of s_{k-1} and zr_k in xi
_BODY_RATE, _WHEEL_RATE = 1, 3  # rows of x_d' that are z1'' and z2''


@dataclass(frozen=True)
class EstimatorDesign:
    """The filter's model and steady-state gain for sample time ``dt``.

    Attributes
    ----------
    dt : float
        Sample time [s].
    phi : np.ndarray
        ``(6, 6)`` Phi_a: one step of ``xi = [x_d, s_{k-1}, zr_k]``.
    gamma_force : np.ndarray
        ``(6,)`` Gamma_a: what the force held over the step adds to ``xi`` [per N].
    output : np.ndarray
        ``(3, 6)`` C_a: the sensors (``SENSOR_NAMES``) from ``xi``.
    output_force : np.ndarray
        ``(3,)`` D_a: what the force of the step that just ended adds to the sensors [per N].
    innovation_gain : np.ndarray
        ``(6, 3)`` M in ``xi_{k|k} = xi_{k|k-1} + M (y_k - C_a xi_{k|k-1} - D_a f_{k-1})``.
    predicted_covariance : np.ndarray
        ``(6, 6)`` P = Cov(xi_k - xi_{k|k-1}), the Riccati solution.
    filtered_covariance : np.ndarray
        ``(6, 6)`` P_f = Cov(xi_k - xi_{k|k}) = (I - M C_a) P.
    process_covariance : np.ndarray
        ``(6, 6)`` Cov(G_a w_k) = q G_a G_a^T, what the road adds to ``xi`` over one step.
    """

    dt: float
    phi: np.ndarray
    gamma_force: np.ndarray
    output: np.ndarray
    output_force: np.ndarray
    innovation_gain: np.ndarray
    predicted_covariance: np.ndarray
    filtered_covariance: np.ndarray
    process_covariance: np.ndarray

    def estimate_std(self) -> np.ndarray:
        """Predicted RMS error of the filtered estimate ``(4,)``: suspension travel [m], body
        rate [m/s], tyre deflection [m], wheel rate [m/s]."""
        return np.sqrt(np.diag(self.filtered_covariance)[:_STATES])


def _check_design_inputs(dt, process_noise, sensor_noise, road_corner_frequency) -> np.ndarray:
    """``sensor_noise`` as a ``(3,)`` array; ValueError naming the first value that is wrong."""
    if not (_is_number(dt) and math.isfinite(dt) and dt > 0):
        raise ValueError(f'dt = {dt!r} must be a finite number of seconds > 0')
    if not (_is_number(process_noise) and math.isfinite(process_noise) and process_noise > 0):
        raise ValueError(f'process_noise = {process_noise!r} must be a finite number > 0 '
                         '[m^2/s]')
    if not (_is_number(road_corner_frequency) and math.isfinite(road_corner_frequency)
            and road_corner_frequency > 0):
        raise ValueError(f'road_corner_frequency = {road_corner_frequency!r} must be a finite '
                         'number of rad/s > 0 (with 0 the road height is a random walk no '
                         'sensor sees: no steady-state filter)')
    reason = check_channels('sensor_noise', sensor_noise, 0.0, strict=True)
    if reason:
        raise ValueError(reason + ' (standard deviations: R positive definite)')
    return np.asarray(sensor_noise, dtype=float)


def _is_number(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def _exact_step(model: StateSpace, dt: float):
    """``Phi (4, 4)``, ``Gamma_f (4,)``, ``Gamma_s (4,)`` of ``model`` (deflection coordinates)
    over ``dt`` [s] with the force and the road rate held."""
    n = _STATES
    # Augmented state [x_d, f, s] with f' = 0, s' = 0: one exponential gives the exact step.
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = model.A
    M[:n, n] = model.B[:, 0]
    M[:n, n + 1] = model.E[:, 1]
    F = expm(M * dt)
    return F[:n, :n], F[:n, n], F[:n, n + 1]


def _sensors(model: StateSpace):
    """``C_a (3, 6)`` and ``D_a (3,)``: the sensors at ``t_k`` from ``xi_k`` and ``f_{k-1}``."""
    road_rate = model.E[:, 1]
    C = np.zeros((len(SENSOR_NAMES), _AUGMENTED))
    D = np.zeros(len(SENSOR_NAMES))
    # The accelerations are left limits: the rows of x_d' with the last step's force and rate.
    # No sensor sees the road height (its column stays 0).
    for sensor, row in enumerate((_BODY_RATE, _WHEEL_RATE)):
        C[sensor, :_STATES] = model.A[row]
        C[sensor, _ROAD_RATE] = road_rate[row]
        D[sensor] = model.B[row, 0]
    C[2, 0] = 1.0  # suspension deflection is x_d[0]
    return C, D


def design_estimator(vehicle: VehicleParameters, dt: float, process_noise: float,
                     sensor_noise, road_corner_frequency: float = DEFAULT_ROAD_CORNER
                     ) -> EstimatorDesign:
    """The steady-state Kalman filter of ``vehicle`` sampled every ``dt``.

    Parameters
    ----------
    vehicle : VehicleParameters
        The car the filter observes.
    dt : float
        Sample time [s].
    process_noise : float
        W [m^2/s]: two-sided intensity of the white noise ``w`` driving the road model
        ``zr' = -a zr + w`` (at frequencies well above ``a``, the road rate's intensity). An
        ISO 8608 road of ``Gd(n0)`` [m^3] driven at ``v`` [m/s] has
        ``W = 2 pi^2 Gd(n0) n0^2 v`` (``qc_road.iso8608.road_rate_intensity``).
    sensor_noise : 1D array_like, shape (3,)
        Standard deviation of each sensor's white noise per sample, in the order of
        ``SENSOR_NAMES``: [m/s^2, m/s^2, m].
    road_corner_frequency : float
        a [rad/s] > 0, the road model's corner: ``2 pi n_min v`` for an ISO 8608 road with
        lowest spatial frequency ``n_min`` [cycles/m] driven at ``v``. It must be > 0: it is
        what makes the road height, and a drift common to the rates, detectable (see the
        module's docstring). Default ``DEFAULT_ROAD_CORNER`` (ISO 8608's n_min at 20 m/s).

    Raises
    ------
    ValueError
        If an input is out of range or the Riccati equation has no stabilising solution.

    Examples
    --------
    >>> from qc_model.vehicle import vehicle_preset
    >>> design = design_estimator(vehicle_preset('table1'), 1e-3, 1e-3, [0.05, 0.05, 5e-4])
    >>> design.innovation_gain.shape
    (6, 3)
    """
    noise = _check_design_inputs(dt, process_noise, sensor_noise, road_corner_frequency)
    dt, process_noise, a = float(dt), float(process_noise), float(road_corner_frequency)
    model = deflection_coordinates(quarter_car(vehicle))
    phi, gamma_f, gamma_s = _exact_step(model, dt)
    alpha = math.exp(-a * dt)
    drift = math.expm1(-a * dt) / dt  # (alpha - 1) / dt: the road rate the model expects per m
    # w_k = int_0^dt e^{-a (dt - t)} w(t) dt has variance W (1 - alpha^2) / (2 a).
    q = process_noise * -math.expm1(-2.0 * a * dt) / (2.0 * a)
    # The wheel acceleration at t_k sees s_{k-1} (tyre damping), and x_{k+1} sees s_k: with
    # xi = x_d alone, measurement and process noise would be correlated, and dlqe has no
    # cross-covariance. Carrying s_{k-1} in the state makes both noises white and independent.
    phi_a = np.zeros((_AUGMENTED, _AUGMENTED))
    phi_a[:_STATES, :_STATES] = phi
    phi_a[:_STATES, _ROAD] = gamma_s * drift
    phi_a[_ROAD_RATE, _ROAD] = drift
    phi_a[_ROAD, _ROAD] = alpha
    gamma_a = np.concatenate([gamma_f, [0.0, 0.0]])
    g_a = np.concatenate([gamma_s / dt, [1.0 / dt, 1.0]]).reshape(_AUGMENTED, 1)
    C, D = _sensors(model)
    R = np.diag(noise ** 2)
    control = python_control()
    try:
        _, P, _ = control.dlqe(phi_a, g_a, C, np.array([[q]]), R)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument,
            control.ControlDimension) as exc:
        raise ValueError(f'no steady-state Kalman filter for dt = {dt}, process_noise = '
                         f'{process_noise}, sensor_noise = {noise.tolist()}, '
                         f'road_corner_frequency = {a}: {exc}') from None
    P = np.asarray(P, dtype=float)
    P = (P + P.T) / 2.0  # symmetric to rounding, so the diagonal is a variance
    M = np.linalg.solve(C @ P @ C.T + R, C @ P).T  # P C^T (C P C^T + R)^-1 (both symmetric)
    P_f = (np.eye(_AUGMENTED) - M @ C) @ P
    return EstimatorDesign(dt, phi_a, gamma_a, C, D, M, P, (P_f + P_f.T) / 2.0,
                           q * (g_a @ g_a.T))


class SteadyStateKalman:
    """Runs the filter one sample at a time.

    Examples
    --------
    >>> from qc_model.vehicle import vehicle_preset
    >>> kalman = SteadyStateKalman(
    ...     design_estimator(vehicle_preset('table1'), 1e-3, 1e-3, [0.05, 0.05, 5e-4]))
    >>> kalman.update([0.0, 0.0, 0.0], 0.0).tolist()  # at rest, nothing measured
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """

    def __init__(self, design: EstimatorDesign):
        self.design = design
        self.reset()

    def reset(self) -> None:
        """Back to the start of an episode: the car at rest at static equilibrium."""
        self._estimate = None  # xi_{k-1|k-1}; None before the first sample

    def update(self, measurement, previous_force) -> np.ndarray:
        """xi_{k|k} (6,) = [x_d, s_{k-1}, zr_k] from y_k (3,) and f_{k-1} [N]. The first call
        after reset uses xi_{0|-1} = 0; later calls predict first:
        xi_{k|k-1} = phi xi_{k-1|k-1} + gamma_force f_{k-1};
        then xi_{k|k} = xi_{k|k-1} + M (y_k - C xi_{k|k-1} - D f_{k-1}).

        Raises ValueError, leaving the filter as it was, if ``measurement`` is not 3 finite
        numbers (``SENSOR_NAMES``) or ``previous_force`` is not finite.
        """
        y = np.asarray(measurement, dtype=float)
        if y.shape != (len(SENSOR_NAMES),) or not np.all(np.isfinite(y)):
            raise ValueError(f'measurement = {measurement!r} must be 3 finite numbers '
                             f'({", ".join(SENSOR_NAMES)})')
        force = float(previous_force)
        if not math.isfinite(force):
            raise ValueError(f'previous_force = {previous_force!r} N must be finite')
        d = self.design
        if self._estimate is None:
            predicted = np.zeros(_AUGMENTED)
        else:
            predicted = d.phi @ self._estimate + d.gamma_force * force
        innovation = y - d.output @ predicted - d.output_force * force
        self._estimate = predicted + d.innovation_gain @ innovation
        return self._estimate.copy()


def estimate_fields(xi) -> tuple:
    """(positions, velocities) for a message in the `state` layout (names sprung_mass,
    unsprung_mass, road), from xi (6,): positions (travel + tyre deflection, tyre deflection,
    0.0) — heights above the road under the wheel, since absolute heights are unobservable (the
    road height estimate xi[5] is a stationarity guess, not published) — velocities (z1', z2',
    s_{k-1} estimate). Plain Python floats.

    Examples
    --------
    >>> estimate_fields([0.01, 0.2, -0.002, 0.1, 0.5, 0.03])
    ((0.008, -0.002, 0.0), (0.2, 0.1, 0.5))
    """
    values = np.asarray(xi, dtype=float).reshape(_AUGMENTED)
    travel, body_rate, tyre, wheel_rate, road_rate = (float(v) for v in values[:_ROAD])
    return (travel + tyre, tyre, 0.0), (body_rate, wheel_rate, road_rate)
