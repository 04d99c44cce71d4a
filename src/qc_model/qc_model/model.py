"""Continuous-time state-space model of the quarter car (contract sections 3-4).

State ``x = [z1, z1', z2, z2']`` (displacements from static equilibrium, positive up [m], and
their rates [m/s]); input ``u`` the actuator force [N]; road input ``w = [zr, zr']``::

    x' = A x + B u + E w
"""

import numpy as np

from qc_model.choices import not_allowed
from qc_model.vehicle import VehicleParameters

__all__ = ['ROAD_INPUTS', 'StateSpace', 'quarter_car']

ROAD_INPUTS = ('displacement', 'force')

class StateSpace:
    """``x' = A x + B u + E w`` with A ``(4, 4)``, B ``(4, 1)``, E ``(4, 2)``."""

    def __init__(self, A, B, E):
        self.A = np.array(A, dtype=float, ndmin=2)
        self.B = np.array(B, dtype=float, ndmin=2)
        self.E = np.array(E, dtype=float, ndmin=2)
        for name, matrix, shape in (('A', self.A, (4, 4)), ('B', self.B, (4, 1)),
                                    ('E', self.E, (4, 2))):
            if matrix.shape != shape:
                raise ValueError(f'{name} has shape {matrix.shape} but should be {shape}')

    def poles(self):
        """Open-loop poles, ``(4,)`` complex [rad/s]."""
        return np.linalg.eigvals(self.A)

    def closed_loop_poles(self, gains):
        """Poles of ``A - B K`` for ``u = -K x``, ``(4,)`` complex [rad/s]."""
        K = np.asarray(gains, dtype=float).reshape(1, 4)
        return np.linalg.eigvals(self.A - self.B @ K)


def quarter_car(vehicle: VehicleParameters, road_input: str = 'displacement',
                road_force_gain: float = 1.0) -> StateSpace:
    """The quarter car of eqs. 4-5 in absolute coordinates ``[z1, z1', z2, z2']``.

    ``road_input``: ``displacement`` (the road height under the tyre, contract section 3), or
    ``force``: the paper's reading (``docs/paper_errata.md`` point 3), where the "road" signal r
    is a force or reference input on the actuator's channel, ``u + road_force_gain * r``, and the
    tyre sees no road.

    Examples
    --------
    >>> from qc_model.vehicle import vehicle_preset
    >>> sorted(quarter_car(vehicle_preset('table1')).poles().real.round(3))
    [-13.262, -13.262, -0.707, -0.707]
    """
    m1, m2 = vehicle.sprung_mass, vehicle.unsprung_mass
    k1, k2 = vehicle.suspension_stiffness, vehicle.tire_stiffness
    b1, b2 = vehicle.suspension_damping, vehicle.tire_damping
    A = [[0.0, 1.0, 0.0, 0.0],
         [-k1 / m1, -b1 / m1, k1 / m1, b1 / m1],
         [0.0, 0.0, 0.0, 1.0],
         [k1 / m2, b1 / m2, -(k1 + k2) / m2, -(b1 + b2) / m2]]
    on_wheel = -1.0 / m2 if vehicle.actuator_on_unsprung else 0.0
    B = [[0.0], [1.0 / m1], [0.0], [on_wheel]]
    if road_input == 'force':
        E = [[0.0, 0.0], [road_force_gain / m1, 0.0], [0.0, 0.0],
             [on_wheel * road_force_gain, 0.0]]
    elif road_input == 'displacement':
        E = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [k2 / m2, b2 / m2]]
    else:
        raise ValueError(not_allowed('road_input', road_input, ROAD_INPUTS))
    return StateSpace(A, B, E)
