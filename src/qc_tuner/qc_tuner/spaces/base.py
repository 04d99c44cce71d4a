"""What every search space is: a ``SearchSpace`` maps positions of the sampler's box to
``Candidate`` designs (ROS-free)."""

from dataclasses import dataclass

import numpy as np

from qc_common.written import written

__all__ = ['Candidate', 'SearchSpace', 'designed_gains']


@dataclass(frozen=True)
class Candidate:
    """What one point of a space sets: 4 ``gains`` (NaN if no design stabilises; ``()`` when it
    sets node parameters), or the ``parameters`` to set (``{node: {parameter: value}}``);
    ``point``: what the record lists of it (the gains, or one value per ``tune`` entry)."""

    gains: tuple
    parameters: dict = None
    point: tuple = ()


class SearchSpace:
    """A space of gain designs: subclasses say how a position becomes 4 gains (``gains``)."""

    name = ''
    dimensions = 0
    seeds = ()               # the seed designs (``qc_tuner.study.SEED_DESIGNS``) it holds
    needs_deflection = False  # its designs feed back the tyre deflection
    record_key = 'gains'     # what a record's episodes list

    def default_bounds(self, vehicle=None, objective: str = 'itse') -> tuple:
        raise NotImplementedError

    def gains(self, positions, spec) -> np.ndarray:
        """The gains ``(p, 4)`` of positions ``(p, d)`` on ``spec``'s car; NaN rows for a
        design that cannot be solved (it then costs +inf)."""
        raise NotImplementedError

    def seed_position(self, design: str, spec, fit: dict = None) -> list:
        """The position of seed ``design`` (one of ``seeds``); ``fit``: its fit, if fitted."""
        raise NotImplementedError

    def candidates(self, positions, spec) -> list:
        return [Candidate(tuple(float(k) for k in row), None, tuple(float(k) for k in row))
                for row in self.gains(positions, spec)]

    def best_gains(self, position, spec) -> list:
        """The gains of one position (None where the space sets no gains)."""
        return [float(k) for k in self.gains(np.asarray(position, float)[None, :], spec)[0]]

    def best_parameters(self, position):
        """``{'/NODE:PARAM': value}`` a position sets, for the result (None: it sets gains
        only)."""
        return None

    def describe(self, position, spec) -> str:
        """One position as the progress line names it."""
        return f'K = {written(list(self.best_gains(position, spec)))}'


def designed_gains(positions, dimensions: int, design) -> np.ndarray:
    """``design(row)``'s 4 gains for each row of ``positions`` ``(p, dimensions)``; NaN where
    the design cannot be solved (``ValueError``)."""
    rows = np.asarray(positions, dtype=float).reshape(-1, dimensions)
    gains = np.full((len(rows), 4), np.nan)
    for index, row in enumerate(rows):
        try:
            gains[index] = design(row)
        except ValueError:
            pass
    return gains
