"""The tests' own semi-active damper: the contract's rule for the coefficient, and the car
integrated with it by scipy's ``solve_ivp`` (written apart from ``qc_model``)."""

import numpy as np
from scipy.integrate import solve_ivp

from support.reference_model import GRAVITY, TABLE1

RANGE = (300.0, 4000.0)


def wanted_coefficient(u, v, low, high):
    if v == 0.0:
        return low
    return min(max(-u / v, low), high)


def coefficients(commands, travel_rates, dt, tau, damping_range=RANGE, b1=TABLE1['b1']):
    """c_k of each step from the commands and z1' - z2' at its start."""
    low, high = damping_range
    fraction = 1.0 - np.exp(-dt / tau) if tau > 0 else 1.0
    c, out = min(max(b1, low), high), []
    for u, v in zip(commands, travel_rates):
        c = c + fraction * (wanted_coefficient(float(u), float(v), low, high) - c)
        out.append(c)
    return np.array(out)


def integrate(road, gains, dt, tau, lift_off, damping_range=RANGE):
    """States (n, 4), coefficients and damper forces (n - 1,) of the car under u = -K x on the
    absolute state (or ``gains(x, z1'')`` if it is a function of the state and the body's
    acceleration just before it, as ``sensors`` reads it), the damper's c_k in place of b1 over
    each step, the road linear between its samples, the tyre unable to pull with ``lift_off``
    (events on its load)."""
    m1, m2, k1, k2, b2 = (TABLE1[k] for k in ('m1', 'm2', 'k1', 'k2', 'b2'))
    static = (m1 + m2) * GRAVITY
    low, high = damping_range
    fraction = 1.0 - np.exp(-dt / tau) if tau > 0 else 1.0

    def load(t, y, zr0, s):
        return static + k2 * (zr0 + s * t - y[2]) + b2 * (s - y[3])

    def rhs(t, y, zr0, s, c):
        z1, v1, z2, v2 = y
        tyre = load(t, y, zr0, s)
        tyre = max(0.0, tyre) if lift_off else tyre
        return [v1, (-k1 * (z1 - z2) - c * (v1 - v2)) / m1, v2,
                (k1 * (z1 - z2) + c * (v1 - v2) + tyre - static) / m2]

    def event(t, y, zr0, s, c):
        return load(t, y, zr0, s)

    y, states, used, forces = np.zeros(4), [np.zeros(4)], [], []
    c = min(max(TABLE1['b1'], low), high)
    acceleration = 0.0  # at rest before the first step
    for k in range(len(road) - 1):
        u = gains(y, acceleration) if callable(gains) else -float(np.dot(gains, y))
        v = y[1] - y[3]
        c = c + fraction * (wanted_coefficient(u, v, low, high) - c)
        used.append(c)
        forces.append(-c * v)
        s, t = (road[k + 1] - road[k]) / dt, 0.0
        while t < dt:
            sol = solve_ivp(rhs, (t, dt), y, args=(road[k], s, c), method='DOP853',
                            rtol=1e-12, atol=1e-14, events=event if lift_off else None,
                            dense_output=True)
            crossings = [te for te in (sol.t_events[0] if lift_off else []) if te > t + 1e-12]
            end = crossings[0] if crossings else dt
            y, t = sol.sol(end), end
        acceleration = rhs(dt, y, road[k], s, c)[1]
        states.append(y)
    return np.array(states), np.array(used), np.array(forces)
