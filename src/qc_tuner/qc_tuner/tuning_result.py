"""A tuning's outcome as the run's stages build it (``qc_tuner.pipeline``): the study's record,
the best it settled on, and each later stage's section; ``to_dict`` is the result file
(docs/results.md). ROS-free."""

from dataclasses import dataclass, field
from typing import Optional

__all__ = ['TuningResult']

_BEST = ('best_gains', 'best_cost', 'best_itse')


@dataclass
class TuningResult:
    """What a tuning found and how it was judged.

    ``record`` is the study's own (``Study.result``: settings, history, runs, episodes); the
    best may be replaced by a later stage (a refinement, the confirmation over DDS) through
    ``add``; ``sections`` holds every later stage's keys in the order they were added.
    """

    record: dict
    best_gains: list
    best_cost: float
    best_itse: Optional[float]
    sections: dict = field(default_factory=dict)

    @classmethod
    def of_study(cls, record: dict) -> 'TuningResult':
        return cls(record, *(record[name] for name in _BEST))

    @property
    def seed(self) -> int:
        return self.record['seed']

    @property
    def best_parameters(self) -> Optional[dict]:
        """The best's ``{'/NODE:PARAM': value}`` of a search that sets parameters (``tune``,
        ``ride_weights``; a later stage's if it replaced the study's), None for gains."""
        return self.sections.get('best_parameters', self.record.get('best_parameters'))

    def section(self, name: str, default=None):
        return self.sections.get(name, default)

    def add(self, section: dict) -> None:
        """A stage's keys; ``best_gains``, ``best_cost`` and ``best_itse`` among them replace
        the best."""
        for name, value in section.items():
            if name in _BEST:
                setattr(self, name, value)
            else:
                self.sections[name] = value

    def to_dict(self) -> dict:
        return {**self.record, **{name: getattr(self, name) for name in _BEST},
                **self.sections}
