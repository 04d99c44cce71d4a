"""Time-response figures of a recorded signal: peak, trough, settling and rise times (ROS-free)."""

from dataclasses import dataclass
import math

import numpy as np

__all__ = ['ResponseMetrics', 'response_metrics']


@dataclass(frozen=True)
class ResponseMetrics:
    """Figures of one signal; times in seconds from the road event (NaN where undefined).

    Attributes
    ----------
    peak, trough : float
        Largest and smallest value [signal units].
    peak_time, trough_time : float
        When they occur.
    settling_time : float
        From the event until the signal stays within the band around its final value (NaN if
        it never settles within the record).
    rise_time_10_90 : float
        From 10 % to 90 % of the way from the initial to the final value (NaN where the signal
        returns to its initial value, e.g. after a bump).
    rise_time_0_100 : float
        From the event (0 %) until the signal first reaches its final value (NaN as above).
    final_value : float
        The steady-state value: the last sample.
    """

    peak: float
    peak_time: float
    trough: float
    trough_time: float
    settling_time: float
    rise_time_10_90: float
    rise_time_0_100: float
    final_value: float


def _crossing(t, y, level, rising):
    hits = np.nonzero(y >= level if rising else y <= level)[0]
    return t[hits[0]] if hits.size else math.nan


def response_metrics(t, y, onset: float = 0.0, band: float = 0.02,
                     settles: bool = True) -> ResponseMetrics:
    """Figures of ``y(t)`` for a disturbance that starts at ``onset`` [s].

    Parameters
    ----------
    t, y : 1D array_like, shape (n,)
        Sample times [s] (increasing) and values.
    onset : float
        Time of the road event; reported times count from it.
    band : float
        Settling band as a fraction of the response's size: of ``|final - initial|`` for a
        step-like response (one that ends at least 10 % of its largest excursion away from where
        it began), else of the largest excursion from the final value.
    settles : bool
        False for a disturbance that never ends (a rough road): no final value, settling or
        rise time.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> m = response_metrics(t, 1.0 - np.exp(-t))
    >>> round(m.rise_time_10_90, 3), round(m.rise_time_0_100, 3), round(m.settling_time, 3)
    (2.197, 10.0, 3.91)
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < 2:
        raise ValueError(f't and y must be 1D of the same length >= 2, got shapes {t.shape} '
                         f'and {y.shape}')
    after = t >= onset
    if not after.any():
        raise ValueError(f'onset {onset:g} s is after the last sample ({t[-1]:g} s)')
    i_peak = int(np.argmax(np.where(after, y, -np.inf)))
    i_trough = int(np.argmin(np.where(after, y, np.inf)))
    if not settles:
        return ResponseMetrics(float(y[i_peak]), float(t[i_peak] - onset), float(y[i_trough]),
                               float(t[i_trough] - onset), math.nan, math.nan, math.nan,
                               math.nan)
    initial, final = y[0], y[-1]
    step = final - initial
    excursion = np.abs(y - final).max()
    step_like = abs(step) >= 0.1 * np.abs(y - initial).max() and step != 0.0
    size = abs(step) if step_like else excursion
    if size == 0.0:
        settling = 0.0
    else:
        outside = np.nonzero(np.abs(y - final) > band * size)[0]
        if outside.size == 0:
            settling = 0.0
        elif outside[-1] >= t.size - max(2, t.size // 100):
            settling = math.nan  # still outside the band at the end of the record
        else:
            settling = t[outside[-1] + 1] - onset
    rise_10_90 = rise_0_100 = math.nan
    if step_like:
        rising = step > 0
        t10 = _crossing(t, y, initial + 0.1 * step, rising)
        t90 = _crossing(t, y, initial + 0.9 * step, rising)
        rise_10_90 = t90 - t10
        rise_0_100 = _crossing(t, y, final, rising) - onset
    return ResponseMetrics(float(y[i_peak]), float(t[i_peak] - onset), float(y[i_trough]),
                           float(t[i_trough] - onset), float(settling), float(rise_10_90),
                           float(rise_0_100), float(final))
