"""State conventions for ``u = -K x`` (contract section 4): which state vector the gains
multiply, and the transform between the two."""

import enum

import numpy as np

from qc_model.choices import not_allowed
from qc_model.model import StateSpace

__all__ = ['CONVENTIONS', 'DEFLECTION_TRANSFORM', 'SENSOR_NAMES', 'StateConvention',
           'deflection_coordinates', 'design_model', 'parse_convention', 'state_vector']

DEFLECTION_TRANSFORM = np.array([[1.0, 0.0, -1.0, 0.0],
                                 [0.0, 1.0, 0.0, 0.0],
                                 [0.0, 0.0, 1.0, 0.0],
                                 [0.0, 0.0, 0.0, 1.0]])
"""T in ``x_d = T x - [0, 0, zr, 0]``: suspension travel, body rate, tyre deflection, wheel rate."""


SENSOR_NAMES = ('body_acceleration', 'wheel_acceleration', 'suspension_deflection')
"""What the car's sensors read, in the ``sensors`` message's order: z1'', z2'' [m/s^2] and the
suspension travel z1 - z2 [m] (contract section 5)."""


class StateConvention(enum.Enum):
    """Which state vector the gains multiply."""

    ABSOLUTE = 'absolute'      # [z1, z1', z2, z2'] (the paper's DofSM, VofSM, DofUM, VofUM)
    DEFLECTION = 'deflection'  # [z1 - z2, z1', z2 - zr, z2'] (travel, body rate, tyre, wheel rate)


CONVENTIONS = tuple(c.value for c in StateConvention)


def parse_convention(name: str) -> StateConvention:
    """The convention called ``name``; ValueError listing the allowed names otherwise."""
    try:
        return StateConvention(name)
    except ValueError:
        raise ValueError(not_allowed('state_convention', name, CONVENTIONS)) from None


def state_vector(convention: StateConvention, positions, velocities):
    """``x`` as a 4-tuple from the ``state`` message's positions ``(z1, z2, zr)`` [m] and
    velocities ``(z1', z2', zr')`` [m/s]."""
    z1, z2, zr = positions
    z1_rate, z2_rate, _ = velocities
    if convention is StateConvention.ABSOLUTE:
        return (z1, z1_rate, z2, z2_rate)
    return (z1 - z2, z1_rate, z2 - zr, z2_rate)


def design_model(model: StateSpace, convention: StateConvention) -> StateSpace:
    """The model in the coordinates the gains of ``convention`` multiply."""
    if convention is StateConvention.ABSOLUTE:
        return model
    return deflection_coordinates(model)


def deflection_coordinates(model: StateSpace) -> StateSpace:
    """The same car in deflection coordinates ``[z1 - z2, z1', z2 - zr, z2']``.

    The road height drops out (moving the whole car and road up changes no force), so the road
    enters only through its rate: the returned E has a zero first column.
    """
    T = DEFLECTION_TRANSFORM
    T_inv = np.linalg.inv(T)
    A = T @ model.A @ T_inv
    B = T @ model.B
    # x = T^-1 (x_d + e3 zr): the zr column is T A T^-1 e3 + T E[:, 0], which vanishes.
    e3 = np.array([0.0, 0.0, 1.0, 0.0])
    road_height = A @ e3 + T @ model.E[:, 0]
    road_rate = T @ model.E[:, 1] - e3
    return StateSpace(A, B, np.column_stack([road_height, road_rate]))
