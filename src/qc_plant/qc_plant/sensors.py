"""The plant's sensors (contract section 5): what a body accelerometer, a wheel accelerometer
and a suspension-deflection sensor read, with opt-in noise and bias (ROS-free).

The true values come from the step itself (``LockstepEpisode.sensor_values``): the
accelerations just before t_k, from the motion of the step that ended there, and the deflection
z1 - z2 at t_k. Each channel then reads ``true + bias + std * n`` with ``n`` standard normal,
drawn from numpy's PCG64 generator seeded with ``noise_seed`` at every episode's start, so two
runs with one seed read the same noise.
"""

import math

import numpy as np

from qc_model.conventions import SENSOR_NAMES
from qc_model.ranges import check_channels

__all__ = ['SensorNoise', 'check_noise', 'measured']


def check_noise(name: str, values, non_negative: bool) -> str:
    """'' if ``values`` is one finite number per channel (>= 0 if ``non_negative``), else why
    not, naming ``name`` and the value."""
    return check_channels(name, values, 0.0 if non_negative else -math.inf)


class SensorNoise:
    """One episode's sensor errors.

    Parameters
    ----------
    std, bias : sequence of 3 floats
        Per channel, in the channel's unit.
    seed : int
        Seed of the episode's noise.
    """

    def __init__(self, std, bias, seed: int):
        self._std = np.asarray(std, dtype=float)
        self._bias = np.asarray(bias, dtype=float)
        self._rng = np.random.default_rng(seed)
        self.active = bool(self._std.any() or self._bias.any())

    def error(self):
        """The next sample's error ``bias + std * n`` per channel (3 floats), or None when
        there is none. Drawn once per sample, whether or not anyone reads it, so the noise of
        step k is the same in every run with this seed."""
        if not self.active:
            return None
        return tuple((self._bias + self._std
                      * self._rng.standard_normal(len(SENSOR_NAMES))).tolist())


def measured(true_values, error) -> tuple:
    """What the sensors read: ``true_values`` (3,) plus ``error`` (``SensorNoise.error``)."""
    if error is None:
        return tuple(true_values)
    return tuple(t + e for t, e in zip(true_values, error))
