"""LQR design of the full-state feedback gains with python-control: on the continuous model
(``control.lqr``), or on the car sampled exactly at the plant's ``dt`` with the force held
(``control.dlqr``), whose K the sampled loop can follow however large the weights
(``qc_controller.sampled_loop``)."""

import math
import numbers
import warnings

import numpy as np

from qc_controller.sampled_loop import zoh_model
from qc_model.choices import not_allowed
from qc_model.conventions import StateConvention, design_model
from qc_model.model import quarter_car
from qc_model.vehicle import VehicleParameters

__all__ = ['LQR_DESIGNS', 'check_design_request', 'check_lqr_design', 'check_weights',
           'comfort_lqr_gains', 'lqr_gains', 'skyhook_gains']

LQR_DESIGNS = ('continuous', 'discrete')
"""What ``lqr_gains`` designs on: the continuous model, or the exact ZOH model at a ``dt``."""


def python_control():
    """python-control, imported at the first design: importing it (and matplotlib with it)
    costs about 0.7 s of CPU, which every controller and tuner start paid, most of them
    never designing (gains given as K)."""
    import control
    return control


def check_weights(q_diag, r) -> str:
    """'' if ``diag(q_diag)`` and ``r`` are valid LQR weights, else the reason they are not."""
    q = list(q_diag)
    if len(q) != 4:
        return f'lqr_q_diag = {q} has {len(q)} elements; it needs exactly 4'
    if not all(math.isfinite(v) and v >= 0.0 for v in q) or not any(v > 0.0 for v in q):
        return (f'lqr_q_diag = {q} must be 4 finite numbers >= 0, not all 0 '
                '(Q positive semi-definite)')
    if not (math.isfinite(r) and r > 0.0):
        return f'lqr_r = {r!r} must be a finite number > 0 (R positive definite)'
    return ''


def check_lqr_design(design, dt=None) -> str:
    """'' if ``design`` is one of ``LQR_DESIGNS`` and, for ``discrete``, ``dt`` [s] a finite
    number > 0 to sample at; else the reason it is not."""
    if design not in LQR_DESIGNS:
        return not_allowed('lqr_design', design, LQR_DESIGNS)
    if design == 'discrete' and (isinstance(dt, bool) or not isinstance(dt, numbers.Real)
                                 or not (math.isfinite(dt) and dt > 0.0)):
        return f"lqr_design = 'discrete' needs the sample time dt > 0 [s], not {dt!r}"
    return ''


def check_design_request(q_diag, r) -> str:
    """'' unless a request names ``q_diag`` weights to design with while ``r`` is 0 (which
    means "no design": the gains would silently stay as they are), else why it is refused."""
    if any(v > 0.0 for v in q_diag) and r == 0.0:
        return (f'lqr_q_diag = {list(q_diag)} designs gains only with lqr_r > 0, and lqr_r is 0 '
                '(no design): set lqr_r too, in the same request or first')
    return ''


def lqr_gains(vehicle: VehicleParameters, q_diag, r: float,
              convention: StateConvention = StateConvention.ABSOLUTE,
              design: str = 'continuous', dt: float = None) -> np.ndarray:
    """Gains ``K`` ``(4,)`` of ``u = -K x`` minimising ``J = int x' Q x + r u^2 dt``
    (``design`` ``continuous``: ``control.lqr``), or ``J = sum_k x_k' Q x_k + r u_k^2`` on the
    car sampled at ``dt`` with the force held over each step, as the plant runs it
    (``discrete``: ``control.dlqr`` on ``qc_controller.sampled_loop.zoh_model``).

    Parameters
    ----------
    vehicle : VehicleParameters
        The car the gains are designed for.
    q_diag : 1D array_like, shape (4,)
        Diagonal of Q, in the units of ``convention``'s state.
    r : float
        Weight on the actuator force [1/N^2].
    convention : StateConvention
        Which state the gains multiply.
    design : str
        ``continuous`` or ``discrete`` (``LQR_DESIGNS``).
    dt : float
        The sample time [s] of the ``discrete`` design (unused by ``continuous``).

    Raises
    ------
    ValueError
        If the weights, design or dt are invalid or the Riccati equation has no stabilising
        solution.

    Examples
    --------
    >>> from qc_model.vehicle import vehicle_preset
    >>> lqr_gains(vehicle_preset('table1'), [1000] * 4, 1e-4).round(1)
    array([   291.6,   2918.8, -21633.3,  -1884.8])
    >>> lqr_gains(vehicle_preset('table1'), [1000] * 4, 1e-4, design='discrete', dt=1e-5).round(1)
    array([   288. ,   2918.1, -21596.5,  -1884.2])
    """
    reason = check_weights(q_diag, r) or check_lqr_design(design, dt)
    if reason:
        raise ValueError(reason)
    control = python_control()
    Q, R = np.diag(np.asarray(q_diag, dtype=float)), np.array([[float(r)]])
    if design == 'discrete':
        # Q and R per step as given: the sampled cost sum_k (x'Qx + r u^2) dt approximates the
        # continuous J with both scaled by dt, which leaves K (of degree 0 in (Q, R)) as it is
        phi, gamma = zoh_model(vehicle, convention, dt)
        solve, what = (lambda: control.dlqr(phi, gamma, Q, R)), f'discrete LQR at dt {dt:g} s'
    else:
        model = design_model(quarter_car(vehicle), convention)
        solve, what = (lambda: control.lqr(model.A, model.B, Q, R)), 'LQR'
    try:
        with warnings.catch_warnings():  # weights at the ends of the doubles' range overflow
            warnings.simplefilter('error', RuntimeWarning)
            K, _, _ = solve()
        K = np.asarray(K, dtype=float).reshape(4)
        if not np.isfinite(K).all():
            raise ValueError(f'the gains came out as {K.tolist()}')
    except (ValueError, RuntimeWarning, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise ValueError(f'no stabilising {what} for lqr_q_diag = {list(q_diag)}, '
                         f'lqr_r = {r}: {exc}') from None
    return K


def skyhook_gains(damping: float) -> np.ndarray:
    """Gains of the skyhook damper ``u = -c z1'`` (``damping`` c [N s/m]): the body's absolute
    rate is the second state in both conventions, so the gains are the same in each."""
    return np.array([0.0, float(damping), 0.0, 0.0])


def comfort_lqr_gains(vehicle: VehicleParameters, travel_weight: float, tyre_weight: float,
                      force_weight: float) -> np.ndarray:
    """Hrovat's comfort LQR: gains minimising
    ``J = int z1''^2 + rho1 (z1 - z2)^2 + rho2 (z2 - zr)^2 + r u^2 dt``.

    The body acceleration ``z1'' = a x + b u`` (``a`` row 2 of the deflection model's A, ``b``
    its B) is weighted through ``Q = a' a + diag(rho1, 0, rho2, 0)``, ``R = b^2 + r`` and the
    cross term ``N = a' b``. The gains multiply the deflection state (travel, body rate, tyre
    deflection, wheel rate): on the absolute state the tyre deflection, and so this design,
    cannot be fed back.

    Parameters
    ----------
    travel_weight, tyre_weight : float
        rho1, rho2 [1/s^4]: (m/s^2)^2 per m^2 of suspension travel and tyre deflection.
    force_weight : float
        r [(m/s^2)^2 / N^2] on the force beyond what the body acceleration already costs.
    """
    weights = {'travel_weight': travel_weight, 'tyre_weight': tyre_weight,
               'force_weight': force_weight}
    for name, value in weights.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                or not math.isfinite(value) or value < 0.0:
            raise ValueError(f'{name} = {value!r} must be a finite number >= 0')
    model = design_model(quarter_car(vehicle), StateConvention.DEFLECTION)
    a, b = model.A[1:2, :], model.B[1:2, :]
    Q = a.T @ a + np.diag([travel_weight, 0.0, tyre_weight, 0.0])
    R = b.T @ b + force_weight
    control = python_control()
    try:
        K, _, _ = control.lqr(model.A, model.B, Q, R, a.T @ b)
    except (ValueError, np.linalg.LinAlgError, control.ControlArgument) as exc:
        raise ValueError(f'no stabilising comfort LQR for rho1 = {travel_weight}, rho2 = '
                         f'{tyre_weight}, r = {force_weight}: {exc}') from None
    return np.asarray(K, dtype=float).reshape(4)
