"""What a study searches: each search space maps the sampler's box to what a candidate sets
(ROS-free). One module a space, each a ``SearchSpace`` (``qc_tuner.spaces.base``); ``SPACES``
holds the tuner's ``search_space`` choices, and ``tune`` (``qc_tuner.spaces.tune``) is built
from the ``tune`` parameter's entries.

    space = SPACES['lqr_weights']
    lower, upper = space.default_bounds(vehicle, 'ride')
    space.candidates(positions, spec)    # one Candidate per row: its gains, what the record lists

A new space is one module with a ``SearchSpace`` subclass and one line in ``SPACES``.
"""

import numpy as np

from qc_model.choices import not_allowed
from qc_tuner.spaces.base import SearchSpace
from qc_tuner.spaces.comfort_lqr import ComfortLqrSpace
from qc_tuner.spaces.gains import GainsSpace
from qc_tuner.spaces.lqr_weights import LqrWeightsSpace
from qc_tuner.spaces.ride_weights import RideWeightsSpace

__all__ = ['SEARCH_SPACES', 'SPACES', 'default_bounds', 'gains_of', 'space_named']

SPACES = {space.name: space for space in (GainsSpace(), LqrWeightsSpace(), ComfortLqrSpace(),
                                          RideWeightsSpace())}
SEARCH_SPACES = tuple(SPACES)
"""The ``search_space`` choices (``tune`` is set by the tuner's ``tune`` parameter instead)."""


def space_named(name: str) -> SearchSpace:
    """The space ``name``; ValueError naming the choices."""
    if name not in SPACES:
        raise ValueError(not_allowed('search_space', name, SEARCH_SPACES))
    return SPACES[name]


def default_bounds(search_space: str, vehicle=None, objective: str = 'itse') -> tuple:
    """``(lower, upper)`` of ``search_space`` for ``objective`` on ``vehicle``."""
    return space_named(search_space).default_bounds(vehicle, objective)


def gains_of(search_space: str, positions, spec) -> np.ndarray:
    """The gains ``(p, 4)`` that positions ``(p, d)`` of ``search_space`` stand for."""
    return space_named(search_space).gains(positions, spec)
