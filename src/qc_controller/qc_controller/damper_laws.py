"""The semi-active damper's own laws, which switch the damping between its ends (ROS-free):
``add``, the acceleration-driven damper, and ``sh_add``, its mix with skyhook (Savaresi,
Silani & Bittanti 2005; Savaresi & Spelta 2007). Each step they ask the damper for the force
of the coefficient they choose, ``u = -c (z1' - z2')``, which the plant's rule
(``qc_model.semi_active``) sets exactly:

- ``add``: ``c_max`` when ``z1'' (z1' - z2') > 0``, else ``c_min``;
- ``sh_add``: where the body's rate dominates, ``z1'^2 - a^2 z1''^2 > 0`` with
  ``a = 1 / (2 pi f_c)``, skyhook's switch, ``c_max`` when ``z1' (z1' - z2') > 0``; where the
  acceleration does, ADD's; ``f_c`` (``sh_add_crossover`` [Hz]) the crossover between them.

``z1''`` is the plant's ``sensors`` body acceleration, the one just before the state's instant,
as a car's accelerometer reads it. Written here: no maintained library has these switching laws.
"""

import math

import numpy as np

from qc_model.semi_active import DEFAULT_DAMPING_RANGE

__all__ = ['DAMPER_LAWS', 'DEFAULT_SH_ADD_CROSSOVER', 'SH_ADD_CROSSOVER_RANGE', 'DamperLaw',
           'switched_damping']

DAMPER_LAWS = ('add', 'sh_add')
DEFAULT_SH_ADD_CROSSOVER = 2.0
"""f_c [Hz]: between the body's resonance (about 1.2 Hz) and the wheel's (about 9 Hz)."""
SH_ADD_CROSSOVER_RANGE = (0.01, 100.0)


def switched_damping(law: str, body_rate, body_acceleration, travel_rate, damping_range,
                     crossover: float = DEFAULT_SH_ADD_CROSSOVER):
    """The coefficient [N s/m] ``law`` chooses from ``z1'`` [m/s], ``z1''`` [m/s^2] and
    ``z1' - z2'`` [m/s] (scalars or arrays alike, ``crossover`` [Hz] too)."""
    low, high = damping_range
    body_rate = np.asarray(body_rate, dtype=float)
    body_acceleration = np.asarray(body_acceleration, dtype=float)
    travel_rate = np.asarray(travel_rate, dtype=float)
    add = body_acceleration * travel_rate > 0.0
    if law == 'add':
        hard = add
    else:
        a = 1.0 / (2.0 * math.pi * np.asarray(crossover, dtype=float))
        sky = body_rate * travel_rate > 0.0
        hard = np.where(body_rate ** 2 - (a * body_acceleration) ** 2 > 0.0, sky, add)
    return np.where(hard, high, low)


class DamperLaw:
    """``law`` (``add`` or ``sh_add``) for the car the plant announces: its damping range, and
    the steps' inputs (the state, and the body acceleration its sensors read)."""

    lookahead_steps = 0
    lag_time_constant = 0.0
    reads_sensors = True

    def __init__(self, law: str, damping_range=DEFAULT_DAMPING_RANGE,
                 crossover: float = DEFAULT_SH_ADD_CROSSOVER):
        self.law, self.damping_range = law, tuple(float(c) for c in damping_range)
        self.crossover = float(crossover)

    def force(self, x, road_now, lookahead=(), applied=0.0, body_acceleration=0.0) -> float:
        """The wanted force [N] in state ``x`` = (z1, z1', z2, z2')."""
        travel_rate = x[1] - x[3]
        c = switched_damping(self.law, x[1], body_acceleration, travel_rate,
                             self.damping_range, self.crossover)
        return float(-c * travel_rate)

    def describe(self) -> str:
        low, high = self.damping_range
        crossover = f', crossover {self.crossover:g} Hz' if self.law == 'sh_add' else ''
        return f'{self.law}: damping switched between {low:g} and {high:g} N s/m{crossover}'
