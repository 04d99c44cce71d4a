"""State conventions for ``u = -K x`` (contract section 4)."""

import enum

from qc_common.choices import not_allowed
from qc_plant.model import StateSpace, deflection_coordinates

__all__ = ['StateConvention', 'design_model', 'parse_convention', 'state_vector']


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
