"""Node parameters (the tuner's ``tune``): a position holds one value per entry (log10 of a
``log`` entry's); a candidate sets them on its nodes, and no gains
(``qc_tuner.parameter_space`` parses the entries)."""

from qc_tuner.spaces.base import Candidate, SearchSpace

__all__ = ['TuneSpace']


class TuneSpace(SearchSpace):
    """``parameter_space``'s entries as a search space."""

    name = 'tune'
    record_key = 'values'

    def __init__(self, parameter_space):
        self.parameter_space = parameter_space
        self.dimensions = parameter_space.dimensions

    def default_bounds(self, vehicle=None, objective: str = 'itse') -> tuple:
        return self.parameter_space.bounds()

    def candidates(self, positions, spec) -> list:
        space = self.parameter_space
        return [Candidate((), space.requests(row), tuple(space.values_of(row)))
                for row in positions]

    def best_gains(self, position, spec):
        return None  # the tuned nodes' parameters, not gains (``best_parameters``)

    def best_parameters(self, position) -> dict:
        return self.parameter_space.described(position)

    def describe(self, position, spec) -> str:
        space = self.parameter_space
        return ', '.join(f'{entry.key} = {value:.6g}'
                         for entry, value in zip(space.entries, space.values_of(position)))
