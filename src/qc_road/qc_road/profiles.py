"""Road profiles: the road height under the wheel as a function of time (ROS-free)."""

from dataclasses import dataclass
import math

import numpy as np

from qc_model.choices import not_allowed
from qc_road import iso8608
from qc_road.recorded_road import load_road

__all__ = ['PROFILES', 'RoadProfile']

PROFILES = ('flat', 'pothole', 'bump', 'rough', 'iso8608', 'file')


@dataclass(frozen=True)
class RoadProfile:
    """One road, as the wheel meets it.

    Attributes
    ----------
    profile : str
        ``flat``; ``pothole``: a step of ``amplitude`` at ``start_time``; ``bump``: a speed
        breaker, a half-sine of ``amplitude`` lasting ``length`` from ``start_time``; ``rough``:
        a sine of ``amplitude`` at ``frequency`` from ``start_time``; ``iso8608``: a random road
        of ISO 8608 class ``iso_class`` driven at ``speed`` from ``start_time``
        (``qc_road.iso8608``; ``amplitude`` is not used); ``file``: the recorded road in
        ``file`` from ``start_time``, heights relative to its first sample
        (``qc_road.recorded_road``).
    amplitude : float
        Height of the step, bump or sine [m]; negative for a dip.
    start_time : float
        When the wheel meets the feature [s].
    length : float
        How long the wheel takes over the bump [s].
    frequency : float
        Frequency of the rough road's sine [Hz].
    iso_class : str
        ISO 8608 class, ``A`` (smoothest) to ``H``.
    speed : float
        Vehicle speed over the ISO 8608 road [m/s].
    seed : int
        Phases of the ISO 8608 road: the same seed gives the same road on every machine.
    spatial_frequency_min, spatial_frequency_max : float
        Band of the ISO 8608 road [cycles/m] (default ISO 8608's 0.011 .. 2.83).
    file : str
        CSV (``time,height`` or ``distance,height``, driven at ``speed``) or bag of the
        recorded road.
    """

    profile: str = 'pothole'
    amplitude: float = 0.1
    start_time: float = 0.5
    length: float = 0.5
    frequency: float = 1.0
    iso_class: str = 'C'
    speed: float = 20.0
    seed: int = 1
    spatial_frequency_min: float = iso8608.BAND[0]
    spatial_frequency_max: float = iso8608.BAND[1]
    file: str = ''

    def __post_init__(self):
        if self.profile not in PROFILES:
            raise ValueError(not_allowed('profile', self.profile, PROFILES))
        for name in ('amplitude', 'start_time', 'length', 'frequency'):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f'{name} = {getattr(self, name)!r} must be finite')
        if self.start_time < 0:
            raise ValueError(f'start_time = {self.start_time!r} s must be >= 0')
        if self.length <= 0:
            raise ValueError(f'length = {self.length!r} s must be > 0')
        if self.frequency < 0:
            raise ValueError(f'frequency = {self.frequency!r} Hz must be >= 0')
        reason = iso8608.check_class(self.iso_class)
        if reason:
            raise ValueError(reason)
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f'speed = {self.speed!r} m/s must be > 0')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f'seed = {self.seed!r} must be a whole number >= 0')
        if not (0 < self.spatial_frequency_min < self.spatial_frequency_max <= 1e3):
            raise ValueError(f'spatial_frequency_min = {self.spatial_frequency_min!r} .. '
                             f'spatial_frequency_max = {self.spatial_frequency_max!r} cycles/m '
                             'must have 0 < min < max <= 1000')
        if self.profile == 'file':
            load_road(self.file, self.speed)  # refuse a missing or malformed file now

    @property
    def settles(self) -> bool:
        """False for a road whose excitation never ends (``rough``, ``iso8608``): a response to
        it has no final value, settling or rise time."""
        return self.profile not in ('rough', 'iso8608', 'file')

    @classmethod
    def from_parameters(cls, values: dict) -> 'RoadProfile':
        """The profile of a ``road`` node's parameter values (other keys are ignored)."""
        return cls(**{name: values[name] for name in cls.__dataclass_fields__ if name in values})

    def sample(self, t):
        """Road height [m] and its rate [m/s] at time(s) ``t`` [s].

        ``t`` may be a float or an array; the results have its shape. The step's rate is 0 (the
        plant takes the road as linear between samples, so the rate it integrates is the slope
        between them).

        Examples
        --------
        >>> RoadProfile('pothole', amplitude=0.1, start_time=0.5).sample(1.0)
        (0.1, 0.0)
        """
        t = np.asarray(t, dtype=float)
        tau = t - self.start_time
        on = tau >= 0.0
        a = self.amplitude
        if self.profile == 'flat':
            height, rate = np.zeros_like(t), np.zeros_like(t)
        elif self.profile == 'pothole':
            height, rate = np.where(on, a, 0.0), np.zeros_like(t)
        elif self.profile == 'iso8608':  # from its height at the start, so no step there
            components = iso8608.road_components(
                self.iso_class, self.seed, self.spatial_frequency_min, self.spatial_frequency_max)
            distance = np.maximum(tau, 0.0) * self.speed
            height, slope = iso8608.road_height(components, distance)
            origin, _ = iso8608.road_height(components, 0.0)
            height = np.where(on, height - origin, 0.0)
            rate = np.where(on, slope * self.speed, 0.0)
        elif self.profile == 'file':
            times, heights = load_road(self.file, self.speed)
            height = np.where(on, np.interp(tau, times, heights) - heights[0], 0.0)
            segment = np.clip(np.searchsorted(times, tau, side='right') - 1, 0, times.size - 2)
            slope = np.diff(heights)[segment] / np.diff(times)[segment]
            inside = on & (tau >= times[0]) & (tau < times[-1])
            rate = np.where(inside, slope, 0.0)
        else:  # a sine from start_time: half a period long for the bump, endless when rough
            if self.profile == 'bump':
                on = on & (tau <= self.length)
                w = math.pi / self.length
            else:
                w = 2.0 * math.pi * self.frequency
            height = np.where(on, a * np.sin(w * tau), 0.0)
            rate = np.where(on, a * w * np.cos(w * tau), 0.0)
        if height.ndim == 0:
            return float(height), float(rate)
        return height, rate
