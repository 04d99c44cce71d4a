"""Vehicle parameters of the quarter car and the named presets (contract section 3)."""

from dataclasses import dataclass, fields, replace
import math

from qc_model.choices import not_allowed

__all__ = ['PRESETS', 'PHYSICAL_FIELDS', 'STANDARD_GRAVITY', 'VehicleParameters',
           'vehicle_from_parameters', 'vehicle_preset']

STANDARD_GRAVITY = 9.80665
"""g [m/s^2]: what the static tyre load is made of."""


@dataclass(frozen=True)
class VehicleParameters:
    """Quarter-car parameters, SI units.

    Attributes
    ----------
    sprung_mass : float
        M1, body mass carried by one wheel [kg].
    unsprung_mass : float
        M2, wheel, hub and brake mass [kg].
    suspension_stiffness : float
        k1, spring between body and wheel [N/m].
    tire_stiffness : float
        k2, tyre vertical stiffness [N/m].
    suspension_damping : float
        b1, damper between body and wheel [N s/m].
    tire_damping : float
        b2, tyre damping [N s/m].
    actuator_on_unsprung : bool
        True: the actuator force acts between the masses (up on the body, down on the wheel), as
        eqs. 4-5 write it. False: on the sprung mass only, as the paper's printed numbers were
        computed (``docs/paper_errata.md`` point 2).
    """

    sprung_mass: float
    unsprung_mass: float
    suspension_stiffness: float
    tire_stiffness: float
    suspension_damping: float
    tire_damping: float
    actuator_on_unsprung: bool = True

    def __post_init__(self):
        for name in PHYSICAL_FIELDS:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f'{name} = {value!r} must be a finite number')
            positive = name.endswith('mass') or name.endswith('stiffness')
            if (value <= 0) if positive else (value < 0):
                bound = '> 0' if positive else '>= 0'
                raise ValueError(f'{name} = {value!r} must be {bound}')

    @property
    def static_tire_load(self) -> float:
        """The tyre's load on the road at rest, ``(M1 + M2) g`` [N]."""
        return (self.sprung_mass + self.unsprung_mass) * STANDARD_GRAVITY

    def with_overrides(self, **values):
        """A copy with some physical values replaced; unknown names raise TypeError."""
        unknown = set(values) - set(PHYSICAL_FIELDS)
        if unknown:
            raise TypeError(f'unknown vehicle parameters: {sorted(unknown)}; '
                            f'allowed: {list(PHYSICAL_FIELDS)}')
        return replace(self, **values)


PHYSICAL_FIELDS = tuple(f.name for f in fields(VehicleParameters)
                        if f.name != 'actuator_on_unsprung')

_TABLE1 = VehicleParameters(sprung_mass=300.0, unsprung_mass=59.0,
                            suspension_stiffness=17_000.0, tire_stiffness=180_000.0,
                            suspension_damping=500.0, tire_damping=1_050.0)

PRESETS = {
    # The paper's Table 1 read in SI units: a normal passenger car (body 1.15 Hz, wheel 9.2 Hz).
    'table1': _TABLE1,
    # What the paper's printed numbers were computed with: masses in g used as kg, actuator on
    # the body only (docs/paper_errata.md points 1-2).
    'paper_as_published': replace(_TABLE1, sprung_mass=300_000.0, unsprung_mass=59_000.0,
                                  actuator_on_unsprung=False),
}


def vehicle_preset(name: str) -> VehicleParameters:
    """The preset called ``name``; ValueError listing the presets if there is none."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(not_allowed('vehicle', name, sorted(PRESETS))) from None


def vehicle_from_parameters(values: dict) -> VehicleParameters:
    """The car the plant's parameters describe: preset ``values['vehicle']`` with every physical
    value that is >= 0 (negative means "keep the preset's"); ValueError names what is wrong."""
    overrides = {name: float(values[name]) for name in PHYSICAL_FIELDS
                 if name in values and values[name] >= 0.0}
    return vehicle_preset(values['vehicle']).with_overrides(**overrides)
