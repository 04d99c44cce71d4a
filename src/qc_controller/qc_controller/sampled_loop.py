"""The loop the plant closes around ``u = -K x``, as it is sampled (ROS-free).

The plant holds each step's force over its ``dt`` (zero-order hold) and integrates exactly, so
the loop a K closes is ``x_{k+1} = (Phi - Gamma K) x_k``, with ``Phi``, ``Gamma`` the exact ZOH
sampling of the design model at ``dt`` (``qc_model.discretize.exact_step_matrices``, the
plant's own step), not the continuous ``A - B K``. A continuous design (``control.lqr``) with
large weights puts poles beyond what a hold of a few milliseconds can follow: stable as
designed, unstable as sampled (spectral radius >= 1), and every episode diverges.
``sampled_loop_radius`` says so before an episode runs; ``SampledLoopCheck`` words it for the
controller's log, once per K and dt.
"""

import numpy as np

from qc_common.written import written
from qc_model.conventions import StateConvention, design_model, parse_convention
from qc_model.discretize import exact_step_matrices
from qc_model.model import quarter_car
from qc_model.ranges import PLANT_DT
from qc_model.vehicle import VehicleParameters

__all__ = ['ASSUMED_PLANT_DT', 'SampledLoopCheck', 'sampled_loop_radius', 'zoh_model']

ASSUMED_PLANT_DT = PLANT_DT
"""The plant's default ``dt`` [s], which a controller assumes until an episode's start report
gives the plant's own."""
_WARNED_KEPT = 1024
"""(K, dt) pairs remembered as warned of: a tuning sets a K per candidate, so the memory is
bounded (forgotten all at once, beyond it: at worst a pair is warned of twice)."""


def zoh_model(vehicle: VehicleParameters, convention, dt: float):
    """``(Phi (4, 4), Gamma (4, 1))``: the design model in ``convention``'s state sampled
    exactly at ``dt`` [s] with the force held over the step, ``x_{k+1} = Phi x_k + Gamma u_k``
    (the road's terms aside). ValueError for a ``dt`` that is not a finite number > 0."""
    model = design_model(quarter_car(vehicle), _convention(convention))
    phi, gamma = exact_step_matrices(model.A, model.B, model.E, dt)
    return phi, gamma[:, :1]


def sampled_loop_radius(vehicle: VehicleParameters, gains, convention, dt: float) -> float:
    """Spectral radius of the sampled closed loop ``Phi - Gamma K`` of ``u = -K x``.

    ``Phi``, ``Gamma`` are the exact zero-order-hold sampling of the design model at ``dt``
    (``zoh_model``): what the plant runs, holding each step's force. A radius >= 1 means the
    loop is unstable as sampled (it diverges from any disturbance), however stable the
    continuous ``A - B K`` is; below 1, it settles (by a factor ``radius`` a step, at the
    slowest).

    Parameters
    ----------
    vehicle : VehicleParameters
        The car (its design model: no actuator lag, force limit or lift-off).
    gains : array_like, shape (4,)
        K [N/m, N s/m, N/m, N s/m], multiplying ``convention``'s state.
    convention : StateConvention or str
        Which state K multiplies (``'absolute'`` or ``'deflection'``).
    dt : float
        The sample time [s]: the plant's ``dt``.

    Raises
    ------
    ValueError
        If ``gains`` are not 4 finite numbers, ``convention`` is unknown or ``dt`` is not a
        finite number > 0.

    Examples
    --------
    >>> from qc_model.vehicle import vehicle_preset
    >>> round(sampled_loop_radius(vehicle_preset('table1'), [0.0] * 4, 'absolute', 0.004), 4)
    0.9972
    """
    K = np.asarray(gains, dtype=float)
    if K.shape != (4,) or not np.isfinite(K).all():
        raise ValueError(f'gains = {np.ravel(K).tolist()} must be 4 finite numbers')
    phi, gamma = zoh_model(vehicle, convention, dt)
    return float(np.abs(np.linalg.eigvals(phi - gamma @ K.reshape(1, 4))).max())


def _convention(convention) -> StateConvention:
    return parse_convention(convention) if isinstance(convention, str) else convention


class SampledLoopCheck:
    """The plant's ``dt`` as a controller knows it (``ASSUMED_PLANT_DT`` until a start report
    gives it), and the warning of a K whose sampled loop at that dt is unstable, once for each
    K, car, convention and dt."""

    def __init__(self, dt: float = ASSUMED_PLANT_DT):
        self.dt, self.announced = float(dt), False  # announced: by a start report
        self._warned = set()

    def heard(self, dt: float) -> bool:
        """A start report's ``dt`` [s]; whether it is another than the dt known before."""
        changed = float(dt) != self.dt
        self.dt, self.announced = float(dt), True
        return changed

    def where(self) -> str:
        """The dt known, in words: ``dt 0.004 s``, saying when it is only assumed."""
        return f'dt {self.dt:g} s' + ('' if self.announced else
                                      " (assumed: the plant's default, no start report yet)")

    def warning(self, vehicle: VehicleParameters, gains, convention) -> str:
        """'' or, the first time for this K, car, convention and dt, why the loop K closes,
        sampled at the dt known, is unstable and what to do."""
        K = tuple(float(k) for k in gains)
        key = (K, vehicle, _convention(convention), self.dt)
        if key in self._warned:
            return ''
        radius = sampled_loop_radius(vehicle, K, convention, self.dt)
        if radius < 1.0:
            return ''
        if len(self._warned) >= _WARNED_KEPT:
            self._warned.clear()
        self._warned.add(key)
        return (f'K = {written(list(K))} is unstable in the sampled loop: with the force held '
                f"over the plant's {self.where()}, Phi - Gamma K has spectral radius "
                f'{written(radius, 5)} >= 1, so an episode will diverge. Design at the '
                'sample time (lqr_design:=discrete: control.dlqr on the sampled car), or '
                'use smaller weights (lqr_q_diag / lqr_r) or gains, or a smaller dt')
