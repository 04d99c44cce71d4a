"""The passive car: no force (K = 0); on a car with a semi-active damper, the plain car with
its own ``b1`` (``PlainCar``), which no command to the damper is: at rest (z1' = z2') the rule
sets ``c_min``."""

from qc_tuner.baselines.base import Baseline

__all__ = ['Passive', 'PlainCar', 'is_plain_car']


class PlainCar(tuple):
    """The gains of the plain car (zeros) that say it runs without the controllable damper:
    measured on the plant's numerics with the force actuator given no force (exact, and the
    same car the ride objective normalises by)."""

    def __new__(cls):
        return super().__new__(cls, (0.0, 0.0, 0.0, 0.0))


def is_plain_car(gains) -> bool:
    return isinstance(gains, PlainCar)


class Passive(Baseline):
    name = 'passive'
    state_convention = 'absolute'
    space = 'gains'

    def design(self, vehicle) -> list:
        return [0.0] * 4
