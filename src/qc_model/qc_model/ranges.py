"""The allowed ranges of the settings that more than one package checks, defined once.

Each is ``(low, high)``, inclusive, in SI units. The plant declares its parameters with these,
the tuner and the main job check the episodes they ask for against the same numbers, so a value
one of them accepts is never refused by another.
"""

import math

__all__ = ['ACTUATOR_TIME_CONSTANT_RANGE', 'DIVERGENCE_LIMIT_RANGE', 'DT_RANGE',
           'FORCE_LIMIT_RANGE', 'MIN_REAL_TIME_FACTOR', 'NOISE_SEED_RANGE', 'PLANT_DT',
           'PROCESS_NOISE_RANGE', 'REAL_TIME_FACTOR_RANGE', 'ROAD_CORNER_RANGE',
           'TUNING_DURATION_RANGE', 'TUNING_STEPS_MAX',
           'check_channels', 'check_dt', 'check_range']

DT_RANGE = (1e-5, 0.1)
"""Sample times [s]."""
PLANT_DT = 0.001
"""The plant's default sample time [s] (what a controller assumes before a start report)."""
DIVERGENCE_LIMIT_RANGE = (1e-6, 1e9)
"""Largest allowed ``|state|`` before an episode ends as diverged [m, m/s]."""
TUNING_DURATION_RANGE = (1e-3, 1e4)
"""Episode lengths a tuning may ask for [s] (the plant also runs unlimited episodes)."""
TUNING_STEPS_MAX = 2_000_000
"""Most steps of an episode whose trajectory is kept (a tuning's, or any read on
``episode_trajectory``): 8 doubles a step, 128 MB, half an hour at 1 ms. Each range of
``duration`` and ``dt`` alone admits 1e9 steps, which no machine holds."""
REAL_TIME_FACTOR_RANGE = (0.0, 1000.0)
"""Sim seconds per wall second; 0 runs as fast as possible."""
MIN_REAL_TIME_FACTOR = 0.01
"""Slowest pacing other than 0: a paced step waits at most dt / this long."""
FORCE_LIMIT_RANGE = (0.0, 1e9)
"""The actuator's largest applied force [N]; 0 is no limit."""
ACTUATOR_TIME_CONSTANT_RANGE = (0.0, 100.0)
"""The actuator lag's time constant [s]; 0 is none."""
NOISE_SEED_RANGE = (0, 2 ** 31 - 1)
"""Seeds of the sensor noise."""
PROCESS_NOISE_RANGE = (1e-12, 1e3)
"""The state estimator's road-noise intensity [m^2/s]."""
ROAD_CORNER_RANGE = (1e-6, 1e6)
"""The state estimator's road-model corner frequency [rad/s]."""


def check_range(name: str, value, bounds) -> str:
    """'' if ``low <= value <= high``, else the reason, naming the value and the range.

    Examples
    --------
    >>> check_range('dt', 0.5, DT_RANGE)
    'dt = 0.5 must be within [1e-05, 0.1]'
    """
    low, high = bounds
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        return f'{name} = {value!r} must be within [{low}, {high}]'
    return ''


def check_channels(name: str, values, low: float, strict: bool = False) -> str:
    """'' if ``values`` holds one finite number per sensor channel, each ``>= low`` (``> low``
    if ``strict``), else the reason, naming the value and what is allowed."""
    from qc_model.conventions import SENSOR_NAMES  # (conventions needs nothing from here)
    try:
        numbers = [float(v) for v in values]
    except (TypeError, ValueError):
        numbers = None
    if (numbers is not None and len(numbers) == len(SENSOR_NAMES)
            and all(math.isfinite(v) and (v > low if strict else v >= low) for v in numbers)):
        return ''
    shown = numbers if numbers is not None else repr(values)
    return (f'{name} = {shown} must be {len(SENSOR_NAMES)} finite numbers '
            f'{">" if strict else ">="} {low:g}, one per sensor channel '
            f'({", ".join(SENSOR_NAMES)})')


def check_dt(dt) -> str:
    """'' if ``dt`` [s] is an allowed sample time: in DT_RANGE and a whole number of ns."""
    reason = check_range('dt', dt, DT_RANGE)
    if not reason and abs(round(dt * 1e9) - dt * 1e9) > 1e-3:
        reason = f'dt = {dt!r} s must be a whole number of nanoseconds'
    return reason
