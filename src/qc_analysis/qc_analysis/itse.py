"""ITSE, the paper's cost: ``integral of t e(t)^2 dt`` over an episode (ROS-free).

The error ``e`` is one signal of the ``state`` stream, chosen by name (contract section 7); the
default ``z1-zr`` is the body height against the road under the wheel. The integral is the
trapezoidal rule over the published samples, whoever computes it (the middleware backend from
the received states, the offline backend from its own), so the two agree to rounding.
"""

import numpy as np

from qc_model.choices import not_allowed

__all__ = ['ITSE_SIGNALS', 'check_signal', 'error_signal', 'itse']

ITSE_SIGNALS = {
    'z1-zr': 'body height against the road under the wheel [m]',
    'z1': 'body height from static equilibrium [m]',
    'z1-z2': 'suspension travel [m]',
    'z2-zr': 'tyre deflection [m]',
    'z1_rate': 'body velocity [m/s]',
}


def check_signal(name: str) -> str:
    """'' if ``name`` is an ITSE signal, else the reason naming the allowed ones."""
    return '' if name in ITSE_SIGNALS else not_allowed('itse_signal', name, tuple(ITSE_SIGNALS))


def error_signal(name: str, z1, z2, zr, z1_rate) -> np.ndarray:
    """``e`` from the ``state`` stream's body and wheel heights ``z1``, ``z2`` and road height
    ``zr`` [m] and body velocity ``z1_rate`` [m/s] (arrays of one shape, or broadcastable)."""
    reason = check_signal(name)
    if reason:
        raise ValueError(reason)
    return {'z1-zr': lambda: z1 - zr, 'z1': lambda: np.asarray(z1, dtype=float),
            'z1-z2': lambda: z1 - z2, 'z2-zr': lambda: z2 - zr,
            'z1_rate': lambda: np.asarray(z1_rate, dtype=float)}[name]()


def itse(time, error, axis: int = -1):
    """Trapezoidal ``integral of t e^2 dt``; ``time`` [s] ``(n,)``, ``error`` with n along
    ``axis``. Returns a float for a 1-D ``error``, else an array without that axis."""
    time = np.asarray(time, dtype=float)
    error = np.moveaxis(np.asarray(error, dtype=float), axis, -1)
    if time.ndim != 1 or error.shape[-1:] != time.shape or time.size < 2:
        raise ValueError(f'itse needs n >= 2 times and errors with n along axis {axis}, got '
                         f'{time.shape} and {error.shape}')
    weighted = time * error * error
    value = 0.5 * np.sum(np.diff(time) * (weighted[..., 1:] + weighted[..., :-1]), axis=-1)
    return float(value) if value.ndim == 0 else value
