"""ISO 8608 random roads by the sum-of-sinusoids method (ROS-free).

ISO 8608 gives a road class by its displacement PSD ``Gd(n) = Gd(n0) (n / n0)^-2`` with
``n0 = 0.1`` cycles/m, the classes' geometric-mean ``Gd(n0)`` a factor 4 apart (A: 16e-6 m^3 up to
H: 262144e-6 m^3). A road of that PSD over the band ``[n_min, n_max]`` is generated as

    h(x) = sum_i sqrt(2 Gd(n_i) dn) cos(2 pi n_i x + phi_i)

with ``n_i`` the centres of ``dn``-wide bins covering the band and phases ``phi_i`` uniform in
[0, 2 pi) from numpy's PCG64 generator seeded with ``seed`` (the same on every machine). Each bin
holds exactly its share of the variance, so the road's periodogram over one period ``1 / dn``
matches the class target band by band. Written here because no maintained Python library
generates ISO 8608 roads.
"""

from functools import lru_cache
import math

import numpy as np

from qc_model.choices import not_allowed

__all__ = ['CLASSES', 'N0', 'class_psd', 'road_components', 'road_corner_frequency', 'road_height',
           'road_rate_intensity']

N0 = 0.1  # reference spatial frequency [cycles/m]
WAVINESS = 2.0
CLASSES = {c: 16e-6 * 4.0 ** i for i, c in enumerate('ABCDEFGH')}
"""Geometric-mean Gd(n0) of each class [m^3]."""
BAND = (0.011, 2.83)
"""ISO 8608's spatial frequency range [cycles/m] (wavelengths 0.35 m to 90 m)."""
BIN = 0.002
"""Width of a sinusoid's bin [cycles/m]: the road repeats every 500 m."""


def check_class(iso_class: str) -> str:
    return '' if iso_class in CLASSES else not_allowed('iso_class', iso_class, tuple(CLASSES))


def class_psd(iso_class: str, n) -> np.ndarray:
    """The class's displacement PSD ``Gd(n)`` [m^3] at spatial frequencies ``n`` [cycles/m]."""
    reason = check_class(iso_class)
    if reason:
        raise ValueError(reason)
    return CLASSES[iso_class] * (np.asarray(n, dtype=float) / N0) ** -WAVINESS


@lru_cache(maxsize=16)
def road_components(iso_class: str, seed: int, n_min: float, n_max: float, bin_width=BIN):
    """``(n_i, amplitude_i, phase_i)`` of the road: spatial frequencies [cycles/m], amplitudes
    [m] and phases [rad], as read-only arrays."""
    if not (0.0 < n_min < n_max and math.isfinite(n_max)):
        raise ValueError(f'spatial frequency band {n_min!r} .. {n_max!r} cycles/m must have '
                         '0 < min < max')
    bins = max(1, math.ceil((n_max - n_min) / bin_width - 1e-9))
    width = (n_max - n_min) / bins
    n = n_min + (np.arange(bins) + 0.5) * width
    amplitude = np.sqrt(2.0 * class_psd(iso_class, n) * width)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, bins)
    for array in (n, amplitude, phase):
        array.flags.writeable = False
    return n, amplitude, phase


def road_height(components, distance):
    """Height [m] and slope dh/dx [m/m] at ``distance`` [m] (array) along the road."""
    n, amplitude, phase = components
    distance = np.asarray(distance, dtype=float)
    angle = 2.0 * math.pi * np.multiply.outer(distance, n) + phase
    height = np.cos(angle) @ amplitude
    slope = -np.sin(angle) @ (2.0 * math.pi * n * amplitude)
    return height, slope


def road_rate_intensity(iso_class: str, speed: float) -> float:
    """The white road-rate intensity W [m^2/s] of class ``iso_class`` driven at ``speed`` [m/s].

    With ``Gd(n) = Gd(n0) (n / n0)^-2`` the road height seen in time has the one-sided PSD
    ``Gd(n0) n0^2 v / f^2`` [m^2/Hz], so its rate has the flat one-sided PSD
    ``4 pi^2 Gd(n0) n0^2 v``; as white noise of two-sided intensity (``E[w(t) w(t+s)] =
    W delta(s)``) that is ``W = 2 pi^2 Gd(n0) n0^2 v``. This is the process noise a state
    estimator models the road with (``qc_controller.estimator``).
    """
    reason = check_class(iso_class)
    if reason:
        raise ValueError(reason)
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f'speed = {speed!r} must be a finite number of m/s > 0')
    return 2.0 * math.pi ** 2 * CLASSES[iso_class] * N0 ** 2 * speed  # white for waviness 2


def road_corner_frequency(speed: float, n_min: float = BAND[0]) -> float:
    """The corner [rad/s] below which a road of ISO 8608's band, driven at ``speed`` [m/s],
    has no more content: ``2 pi n_min v`` (the time-domain road model's ``a``)."""
    if not (math.isfinite(speed) and speed > 0.0):
        raise ValueError(f'speed = {speed!r} must be a finite number of m/s > 0')
    return 2.0 * math.pi * n_min * speed
