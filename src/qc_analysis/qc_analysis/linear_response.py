"""The linear view of a controller on an ISO 8608 random road, seed-free (ROS-free).

The quarter car under full-state feedback ``u = -K x`` is linear, so its response to a random
road is set by the closed loop's frequency response and the road's PSD alone: a figure's
variance is ``integral |H(j 2 pi f)|^2 S_zr(f) df``. That is the value a long time-domain run
on any seed converges to, obtained in milliseconds, and it shows at which frequencies a design
gains or loses against the passive car.
"""

import math

import control
import numpy as np

from qc_analysis.ride_metrics import wk_transfer_function
from qc_model.conventions import DEFLECTION_TRANSFORM, StateConvention, parse_convention
from qc_model.model import quarter_car
from qc_road import iso8608

__all__ = ['OUTPUTS', 'SPEEDS', 'closed_loop', 'expected_ride', 'expected_vs_speed',
           'plot_linear_view', 'transmissibility']

OUTPUTS = ('body_acceleration', 'travel', 'tyre_load')
"""The closed loop's outputs: z1'' [m/s^2], z1 - z2 [m], dynamic tyre load / static load [1]."""


def _convention(state_convention) -> StateConvention:
    if isinstance(state_convention, StateConvention):
        return state_convention
    return parse_convention(state_convention)


def closed_loop(vehicle, gains, state_convention) -> control.StateSpace:
    """The car under ``u = -K x`` (``x`` in ``state_convention``'s coordinates) as a
    python-control StateSpace in absolute coordinates, with inputs ``[zr, zr']`` (road height
    [m] and rate [m/s]) and outputs ``OUTPUTS``.

    The response to the road height alone is ``G(s) [1, s]^T`` (see ``transmissibility``): the
    tyre damper passes ``b2 zr'`` straight to the tyre load, so that response is improper and
    no state space with ``zr`` as its only input can carry it.
    """
    model = quarter_car(vehicle)
    K = np.asarray(gains, dtype=float).reshape(4)
    if _convention(state_convention) is StateConvention.ABSOLUTE:
        K_x, k_road = K, 0.0
    else:
        # x_d = T x - [0, 0, zr, 0], so -K x_d = -(K T) x + K3 zr: the tyre-deflection gain
        # pushes on the road height directly, body acceleration included.
        K_x, k_road = K @ DEFLECTION_TRANSFORM, K[2]
    A = model.A - model.B @ K_x.reshape(1, 4)
    E = model.E + model.B @ np.array([[k_road, 0.0]])
    static_load = vehicle.static_tire_load
    k2, b2 = vehicle.tire_stiffness, vehicle.tire_damping
    # z1'' is row 1 of x', so it carries the feedback force and its road term too.
    C = np.vstack([A[1], [1.0, 0.0, -1.0, 0.0], [0.0, 0.0, -k2, -b2]])
    D = np.vstack([E[1], [0.0, 0.0], [k2, b2]])
    C[2], D[2] = C[2] / static_load, D[2] / static_load  # ride_metrics' load, per static load
    return control.ss(A, E, C, D, inputs=['zr', 'zr_rate'], outputs=list(OUTPUTS))


def _stable_loop(vehicle, gains, state_convention) -> control.StateSpace:
    system = closed_loop(vehicle, gains, state_convention)
    poles = system.poles()
    if np.max(poles.real) >= 0.0:
        raise ValueError(
            f'the closed loop of gains {np.ravel(gains).tolist()} '
            f'({_convention(state_convention).value} convention) is unstable (poles '
            f'{np.round(poles, 3).tolist()} rad/s): it has no steady response to a road and '
            'its RMS on a random road is infinite')
    return system


def _road_response(system, omega) -> np.ndarray:
    """``(3, len(omega))`` complex response per metre of road height at ``omega`` [rad/s]:
    the rate input is ``j omega`` times the height."""
    # C (s I - A)^-1 (E0 + s E1) + D0 + s D1 solved for all s at once: python-control's own
    # evaluation loops per frequency and is ten times slower, which the speed sweeps feel.
    A, B, C, D = (np.asarray(m) for m in (system.A, system.B, system.C, system.D))
    s = 1j * np.asarray(omega, dtype=float)
    road = B[:, 0] + s[:, None] * B[:, 1]
    states = np.linalg.solve(s[:, None, None] * np.eye(A.shape[0]) - A, road[..., None])[..., 0]
    return (states @ C.T + D[:, 0] + s[:, None] * D[:, 1]).T


def transmissibility(vehicle, gains, state_convention, frequencies_hz) -> dict:
    """``|H|`` per metre of road height at ``frequencies_hz`` [Hz]: ``body_acceleration``
    [(m/s^2)/m], ``travel`` [m/m] and ``tyre_load`` [1/m] (dynamic over static load).
    ValueError for an unstable closed loop."""
    system = _stable_loop(vehicle, gains, state_convention)
    omega = 2.0 * math.pi * np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    return dict(zip(OUTPUTS, np.abs(_road_response(system, omega))))


def _wk_gain(frequencies_hz) -> np.ndarray:
    num, den = wk_transfer_function()
    s = 2j * math.pi * frequencies_hz
    return np.abs(np.polyval(num, s) / np.polyval(den, s))


def expected_ride(vehicle, gains, state_convention, iso_class, speed, band=iso8608.BAND,
                  points=4000) -> dict:
    """Steady RMS figures on an ISO 8608 road of ``iso_class`` driven at ``speed`` [m/s].

    The road's spatial PSD ``Gd(n)`` over ``band`` [cycles/m] (the generator's default) seen
    at speed v is the temporal height PSD ``S_zr(f) = Gd(f / v) / v`` [m^2/Hz] over
    ``v band`` [Hz]; each figure is ``sqrt(integral |H|^2 S_zr df)``, by the trapezoid rule on
    ``points`` log-spaced frequencies (4000 resolve the resonances to well under 0.5 %).

    Returns ``wk_rms`` (ISO 2631-1 Wk-weighted body acceleration [m/s^2]), ``travel_rms`` [m]
    and ``tyre_load_rms_ratio`` (dynamic tyre load over static load). ValueError for an
    unstable closed loop (whose RMS is infinite) or an invalid speed, band or class.
    """
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f'speed = {speed!r} must be a finite number of m/s > 0')
    n_min, n_max = band
    if not (0.0 < n_min < n_max and math.isfinite(n_max)):
        raise ValueError(f'band {band!r} cycles/m must have 0 < min < max')
    if points < 2:
        raise ValueError(f'points = {points!r} must be >= 2')
    system = _stable_loop(vehicle, gains, state_convention)
    f = np.geomspace(speed * n_min, speed * n_max, int(points))
    road_psd = iso8608.class_psd(iso_class, f / speed) / speed
    power = np.abs(_road_response(system, 2.0 * math.pi * f)) ** 2
    power[0] *= _wk_gain(f) ** 2
    rms = np.sqrt(np.trapezoid(power * road_psd, f, axis=1))
    return dict(zip(('wk_rms', 'travel_rms', 'tyre_load_rms_ratio'), map(float, rms)))


def expected_vs_speed(vehicle, gains, state_convention, iso_class, speeds,
                      band=iso8608.BAND) -> np.ndarray:
    """``wk_rms`` [m/s^2] of ``expected_ride`` at each of ``speeds`` [m/s]."""
    return np.array([expected_ride(vehicle, gains, state_convention, iso_class, v,
                                   band)['wk_rms'] for v in np.ravel(speeds)])


_PANELS = (('body_acceleration', 'body acceleration z1\'\' / zr [(m/s$^2$)/m]'),
           ('travel', 'suspension travel (z1 - z2) / zr [m/m]'),
           ('tyre_load', 'dynamic tyre load / static load / zr [1/m]'))
_CLASS_STYLES = ('-', '--', ':', '-.')
SPEEDS = np.linspace(5.0, 40.0, 15)
"""Default speeds of ``plot_linear_view`` [m/s]."""


def plot_linear_view(path, designs, vehicle, iso_classes=('B', 'C', 'D'),
                     speeds=SPEEDS):
    """PNG at ``path``: the transmissibilities of ``designs`` (``{name: (gains,
    state_convention)}``) over 0.1-30 Hz, and their expected Wk RMS against speed [m/s] on
    the ISO 8608 classes ``iso_classes``. Returns ``path``."""
    from matplotlib.figure import Figure  # no pyplot: no global backend, Agg by savefig

    frequencies = np.geomspace(0.1, 30.0, 600)
    figure = Figure(figsize=(12, 9), layout='constrained')
    axes = figure.subplots(2, 2).ravel()
    for index, (name, (gains, convention)) in enumerate(designs.items()):
        colour = f'C{index % 10}'
        curves = transmissibility(vehicle, gains, convention, frequencies)
        for axis, (output, _) in zip(axes, _PANELS):
            axis.loglog(frequencies, curves[output], color=colour, label=name)
        for iso_class, style in zip(iso_classes, _CLASS_STYLES * len(iso_classes)):
            axes[3].plot(speeds, expected_vs_speed(vehicle, gains, convention, iso_class,
                                                   speeds),
                         color=colour, linestyle=style, label=f'{name}, class {iso_class}')
    for axis, (_, label) in zip(axes, _PANELS):
        axis.set(xlabel='frequency [Hz]', ylabel=label)
        axis.grid(True, which='both', alpha=0.3)
        axis.legend(loc='best', fontsize='small')
    axes[3].set(xlabel='speed [m/s]', ylabel='expected Wk-weighted RMS z1\'\' [m/s$^2$]',
                title=f'ISO 8608 classes {", ".join(iso_classes)}')
    axes[3].grid(True, alpha=0.3)
    axes[3].legend(loc='best', fontsize='small')
    figure.suptitle('Linear view, seed-free: transmissibility per metre of road height and '
                    'expected ride on ISO 8608 roads')
    figure.savefig(path, dpi=110)
    return path
