"""What every baseline is: a design a suspension engineer would try first, fixed or fitted to
the tuning's objective, that the tuned one must beat (ROS-free)."""

import itertools

import numpy as np

__all__ = ['Baseline', 'fit_on_grid', 'fit_on_log_line', 'least_cost']


class Baseline:
    """A design: ``name``, the ``state_convention`` its gains multiply, ``space`` (the search
    space its parameters are a point of, ``qc_tuner.spaces``; '' for none) and either
    ``design(vehicle)`` (fixed: its gains, with ``parameters``) or ``fit(spec, design_cost,
    skyhook_bounds, coarse)`` (fitted on the tuning's episode ``spec``, its car and sample time:
    ``{'gains', 'state_convention', 'parameters', 'cost'}``, ``design_cost(designs)`` being the
    tuning's cost of each ``(gains, convention)``: the mean over its roads, limits included, on
    its car)."""

    name = ''
    state_convention = 'deflection'
    space = ''
    fitted = False
    parameters = {}  # a fixed design's (a fitted one's are its fit's)

    def applies(self, spec) -> bool:
        """Whether it is a design to beat on ``spec``'s car (a law needing what the car
        lacks is not)."""
        return True

    def design(self, vehicle) -> list:
        raise NotImplementedError(f'{self.name} is fitted: call fit')

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        raise NotImplementedError(f'{self.name} is a fixed design: call design')


def least_cost(cost, candidates, design):
    """The candidate of the least ``cost`` of its ``design`` and that cost (the first of equal
    ones; NaN costs count as +inf)."""
    candidates = list(candidates)
    costs = np.asarray(cost([design(c) for c in candidates]), dtype=float)
    index = int(np.argmin(np.where(np.isnan(costs), np.inf, costs)))
    return candidates[index], float(costs[index])


def fit_on_log_line(cost, design, lower: float, upper: float, points: int = 16):
    """The value in ``[lower, upper]`` (``0 < lower < upper``) whose ``design`` has the least
    ``cost``, and that cost: ``points`` log-spaced, then twice as many again, finer, around the
    best (the best is often at an edge of what a limit allows: this homes in on it)."""
    best, best_cost = least_cost(cost, np.geomspace(lower, upper, points), design)
    step = (upper / lower) ** (1.0 / (points - 1))
    for _ in range(2):
        finer = np.geomspace(max(lower, best / step), min(upper, best * step), points)
        best, best_cost = min([(best, best_cost), least_cost(cost, finer, design)],
                              key=lambda pair: pair[1])
        step = step ** (2.0 / (points - 1))
    return float(best), float(best_cost)


def fit_on_grid(cost, design, grid: dict, points: int = 5):
    """The point of ``grid`` (``{axis: (low, high)}``) whose ``design`` has the least ``cost``
    and that cost: ``points`` per axis, then 3 per axis at a third of the grid's step around
    the best (the finer look keeps the coarse best if none beats it)."""
    axes = [np.linspace(low, high, points) for low, high in grid.values()]
    steps = [(high - low) / (points - 1) for low, high in grid.values()]
    best = least_cost(cost, list(itertools.product(*axes)), design)
    around = [np.array([-1.0, 0.0, 1.0]) * step / 3.0 + centre
              for centre, step in zip(best[0], steps)]
    return min([best, least_cost(cost, list(itertools.product(*around)), design)],
               key=lambda pair: pair[1])
