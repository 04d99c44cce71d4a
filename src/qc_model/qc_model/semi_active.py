"""The semi-active damper's rule (contract section 3), ROS-free: a valve sets the damping
coefficient within ``damping_range``; the controller's command is the force it wants.

At the start of step k, with ``v_k = z1' - z2'``::

    c_hat_k = clip(-u_k / v_k, c_min, c_max)        (c_min where v_k = 0)
    c_k     = c_{k-1} + (1 - exp(-dt / tau)) (c_hat_k - c_{k-1}),   c_{-1} = clip(b1)

(``c_k = c_hat_k`` without a valve lag, tau = 0). ``c_k`` replaces the passive damper ``b1`` and
is held over the step, so the step stays linear (``qc_model.exact_step``). The damper's force is
``-c v``: it can only take energy out of the suspension.
"""

import math

import numpy as np

from qc_model.choices import not_allowed

__all__ = ['ACTUATORS', 'DEFAULT_DAMPING_RANGE', 'check_actuator', 'check_damping_range',
           'damper_matrix', 'damping_sequence', 'initial_damping', 'next_damping',
           'valve_fraction']

ACTUATORS = ('active', 'semi_active')
"""``active``: a force actuator beside the passive damper; ``semi_active``: a controllable
damper in its place."""
DEFAULT_DAMPING_RANGE = (300.0, 4000.0)
"""``[c_min, c_max]`` of a car's continuously controlled damper [N s/m]."""


def check_actuator(value, name: str = 'actuator') -> str:
    """'' if ``value`` names an actuator, else why not."""
    return '' if value in ACTUATORS else not_allowed(name, value, ACTUATORS)


def check_damping_range(value, name: str = 'damping_range') -> str:
    """'' if ``value`` is two finite numbers ``0 < c_min <= c_max`` [N s/m], else why not."""
    try:
        numbers = [float(v) for v in value]
    except (TypeError, ValueError):
        numbers = None
    if (numbers is not None and len(numbers) == 2 and all(math.isfinite(v) for v in numbers)
            and 0.0 < numbers[0] <= numbers[1]):
        return ''
    shown = numbers if numbers is not None else repr(value)
    return (f'{name} = {shown} must be two finite numbers [c_min, c_max] in N s/m with '
            '0 < c_min <= c_max')


def initial_damping(passive_damping: float, damping_range) -> float:
    """``c_{-1}``: the car's passive damper ``b1`` [N s/m] clipped into the range."""
    low, high = damping_range
    return float(min(max(passive_damping, low), high))


def next_damping(previous, command, travel_rate, damping_range, valve: float):
    """``c_k`` [N s/m] from ``c_{k-1}`` (``previous``), the wanted force ``command`` [N] and
    ``v_k`` (``travel_rate`` [m/s]); ``valve`` = 1 - exp(-dt / tau) (1 without a lag). Scalars or
    arrays alike."""
    low, high = damping_range
    command, travel_rate = np.asarray(command, dtype=float), np.asarray(travel_rate, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        wanted = np.where(travel_rate != 0.0,
                          np.clip(-command / np.where(travel_rate != 0.0, travel_rate, 1.0),
                                  low, high), low)
    wanted = np.where(np.isnan(wanted), low, wanted)  # a NaN command: the valve's softest
    if valve == 1.0:
        return wanted
    return previous + valve * (wanted - previous)


def valve_fraction(dt: float, time_constant: float) -> float:
    """``1 - exp(-dt / tau)``: how far the valve moves towards the wanted coefficient in a
    step (1 without a lag)."""
    return 1.0 - math.exp(-dt / time_constant) if time_constant > 0.0 else 1.0


def damping_sequence(commands, travel_rates, damping_range, dt: float, time_constant: float,
                     passive_damping: float) -> np.ndarray:
    """``c_k`` for every sample of a run, as the plant computes them step by step, from the
    commands ``(n,)`` or ``(n, p)`` [N] and ``z1' - z2'`` of the same shape [m/s]."""
    commands = np.asarray(commands, dtype=float)
    travel_rates = np.asarray(travel_rates, dtype=float)
    valve = valve_fraction(dt, time_constant)
    damping = np.empty(commands.shape)
    previous = np.full(commands.shape[1:], initial_damping(passive_damping, damping_range))
    for k in range(len(commands)):
        previous = damping[k] = next_damping(previous, commands[k], travel_rates[k],
                                             damping_range, valve)
    return damping


def damper_matrix(vehicle) -> np.ndarray:
    """``dA/dc`` (4, 4) of the absolute-coordinate model: how the damping coefficient between
    the masses enters ``x' = A x`` (rows z1'', z2''; columns z1', z2')."""
    m1, m2 = vehicle.sprung_mass, vehicle.unsprung_mass
    matrix = np.zeros((4, 4))
    matrix[1, 1], matrix[1, 3] = -1.0 / m1, 1.0 / m1
    matrix[3, 1], matrix[3, 3] = 1.0 / m2, -1.0 / m2
    return matrix
