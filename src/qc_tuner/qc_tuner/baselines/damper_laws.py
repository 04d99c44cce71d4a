"""The semi-active damper's switching laws (``qc_controller.damper_laws``: ``add``, and
``sh_add`` with its crossover fitted) as designs, and as designs to beat on a car with a
semi-active damper. Measured on the plant's numerics (offline, the same to 1e-9 as over DDS),
as every law baseline is."""

from dataclasses import dataclass

from qc_controller.damper_laws import DEFAULT_SH_ADD_CROSSOVER
from qc_tuner.baselines.base import fit_on_log_line
from qc_tuner.baselines.laws import DAMPER_LAW
from qc_tuner.baselines.semi_active import SemiActiveBaseline

__all__ = ['Add', 'DamperLawDesign', 'ShAdd']

SH_ADD_CROSSOVERS = (0.3, 30.0)
"""The crossover frequencies [Hz] ``sh_add`` is fitted within."""


@dataclass(frozen=True)
class DamperLawDesign:
    """``law`` (``add`` or ``sh_add``) with sh_add's ``crossover`` [Hz]."""

    law: str
    crossover: float = DEFAULT_SH_ADD_CROSSOVER

    def parameters(self) -> dict:
        """What sets it on qc_controller (the plant's damping range is the car's)."""
        return {'law': self.law, 'sh_add_crossover': float(self.crossover)}

    def described(self) -> dict:
        return self.parameters()


class Add(SemiActiveBaseline):
    """ADD: nothing to fit (it switches between the ends of the car's range)."""

    name = 'add'
    state_convention = DAMPER_LAW
    space = ''  # (no search space holds a switching law)

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        design = DamperLawDesign('add')
        return {'gains': design, 'state_convention': DAMPER_LAW, 'parameters': {},
                'cost': float(design_cost([(design, DAMPER_LAW)])[0])}


class ShAdd(SemiActiveBaseline):
    name = 'sh_add'
    state_convention = DAMPER_LAW
    space = ''  # (no search space holds a switching law)

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        def design(crossover):
            return DamperLawDesign('sh_add', float(crossover)), DAMPER_LAW
        best, cost = fit_on_log_line(design_cost, design, *SH_ADD_CROSSOVERS,
                                     8 if coarse else 12)
        return {'gains': design(best)[0], 'state_convention': DAMPER_LAW,
                'parameters': {'crossover': best}, 'cost': cost}
