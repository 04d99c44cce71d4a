"""Road profiles: the road height under the wheel as a function of time (ROS-free)."""

from dataclasses import dataclass
import math

import numpy as np

from qc_common.choices import not_allowed

__all__ = ['PROFILES', 'RoadProfile']

PROFILES = ('flat', 'pothole', 'bump', 'rough')


@dataclass(frozen=True)
class RoadProfile:
    """One road, as the wheel meets it.

    Attributes
    ----------
    profile : str
        ``flat``; ``pothole``: a step of ``amplitude`` at ``start_time``; ``bump``: a speed
        breaker, a half-sine of ``amplitude`` lasting ``length`` from ``start_time``; ``rough``:
        a sine of ``amplitude`` at ``frequency`` from ``start_time``.
    amplitude : float
        Height of the step, bump or sine [m]; negative for a dip.
    start_time : float
        When the wheel meets the feature [s].
    length : float
        How long the wheel takes over the bump [s].
    frequency : float
        Frequency of the rough road's sine [Hz].
    """

    profile: str = 'pothole'
    amplitude: float = 0.1
    start_time: float = 0.5
    length: float = 0.5
    frequency: float = 1.0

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

    @property
    def settles(self) -> bool:
        """False for a road whose excitation never ends (``rough``): a response to it has no
        final value, settling or rise time."""
        return self.profile != 'rough'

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
