"""The controller's parameters: declared, checked, and the LQR design they ask for.

``gains`` is always the K in use. Setting ``lqr_q_diag``/``lqr_r`` (or, while a design is active,
``vehicle``, ``state_convention`` or ``lqr_design``) redesigns K with ``control.lqr`` (or, with
``lqr_design: discrete``, ``control.dlqr`` at the plant's dt), and the request gets the designed
``gains`` added, so what ``ros2 param get`` shows is applied.
"""

import math

from rclpy.parameter import Parameter

from qc_common.params import check_choice, check_finite_array, declare
from qc_controller.damper_laws import DAMPER_LAWS, DEFAULT_SH_ADD_CROSSOVER, SH_ADD_CROSSOVER_RANGE
from qc_controller.estimator import DEFAULT_ROAD_CORNER
from qc_controller.lqg import (
    DEFAULT_PROCESS_NOISE,
    DEFAULT_SENSOR_NOISE,
    STATE_SOURCES,
    check_state_source,
)
from qc_controller.lqr import LQR_DESIGNS, check_design_request, lqr_gains
from qc_controller.preview_feedback import (
    DEFAULT_MPC_HORIZON,
    DEFAULT_MPC_TRAVEL_LIMIT,
    DEFAULT_RIDE_WEIGHTS,
    LawSettings,
)
from qc_controller.preview_lq import check_ride_weights
from qc_model.conventions import CONVENTIONS, parse_convention
from qc_model.ranges import PROCESS_NOISE_RANGE, ROAD_CORNER_RANGE, check_channels
from qc_model.vehicle import PRESETS, vehicle_preset

__all__ = ['DESIGNING_LAWS', 'DESIGN_INPUTS', 'LAWS', 'check', 'check_law', 'declare_parameters',
           'design_active', 'designed_gains', 'discrete_design', 'filter_settings',
           'law_settings', 'needs_design', 'set_error', 'start_error']

DESIGN_INPUTS = ('lqr_q_diag', 'lqr_r', 'vehicle', 'state_convention', 'lqr_design')
"""The parameters a design of K is made from."""
LAWS = ('state_feedback', 'preview_lq', 'mpc', *DAMPER_LAWS)
"""How the force is computed: ``u = -K x``, or the preview LQ or the MPC designed for the
plant's car, or a semi-active damper's switching law (``qc_controller.damper_laws``)."""
DESIGNING_LAWS = ('preview_lq', 'mpc', *DAMPER_LAWS)
"""The laws that design for the car the plant announces (``qc_controller.preview_feedback``)."""


def declare_parameters(node) -> None:
    declare(node, 'gains', [0.0, 0.0, 0.0, 0.0],
            'K in u = -K x [N/m, N s/m, N/m, N s/m]; 4 finite numbers')
    declare(node, 'state_convention', 'absolute', 'what x is', choices=CONVENTIONS)
    declare(node, 'vehicle', 'table1', 'vehicle preset the LQR design uses',
            choices=sorted(PRESETS))
    declare(node, 'lqr_q_diag', [0.0, 0.0, 0.0, 0.0],
            'diagonal of the LQR state weight Q (4 numbers >= 0); with lqr_r > 0 and any '
            'of these > 0, gains are designed by LQR, else used as given')
    declare(node, 'lqr_r', 0.0, 'LQR force weight R [1/N^2]; 0 = no design', 0.0, 1e12)
    declare(node, 'lqr_design', 'continuous', 'what the LQR design of gains is made on: '
            'continuous (control.lqr on the continuous car) or discrete (control.dlqr on the '
            "car sampled exactly at the plant's dt with the force held, redesigned when an "
            'episode starts at another dt)', choices=LQR_DESIGNS)
    declare(node, 'law', 'state_feedback', 'how the force is computed: state_feedback '
            "(u = -K x), preview_lq (a discrete LQ designed for the car the plant announces, "
            'its actuator lag a state, its road_lookahead fed forward; weights ride_weights) '
            'or mpc (the same cost over mpc_horizon steps on OSQP, within the car\'s force '
            'limit, mpc_travel_limit and no planned lift-off); for a semi-active damper, add '
            '(the acceleration-driven damper: c_max when z1\'\' (z1\' - z2\') > 0, else c_min, '
            'z1\'\' from sensors) or sh_add (skyhook below sh_add_crossover, ADD above)',
            choices=LAWS)
    declare(node, 'sh_add_crossover', DEFAULT_SH_ADD_CROSSOVER,
            "sh_add's crossover between skyhook and ADD [Hz]", *SH_ADD_CROSSOVER_RANGE)
    declare(node, 'mpc_horizon', DEFAULT_MPC_HORIZON, "mpc's horizon [steps] (the road ahead "
            'beyond the look-ahead is level)', 1, 10000)
    declare(node, 'mpc_travel_limit', DEFAULT_MPC_TRAVEL_LIMIT,
            "the suspension travel |z1 - z2| mpc plans within [m] (a soft limit); 0 = none",
            0.0, 10.0)
    declare(node, 'mpc_time_limit', 0.0, "the longest an mpc solve may take [s]; a later one "
            'is dropped and that step takes preview_lq (counted in the law report on '
            'episode_status); 0 = no limit', 0.0, 10.0)
    declare(node, 'ride_weights', list(DEFAULT_RIDE_WEIGHTS),
            "preview_lq's cost per step, body acceleration^2 + w_travel (z1 - z2)^2 + w_tyre "
            '(z2 - zr)^2 + w_force u^2: [w_travel 1/s^4, w_tyre 1/s^4, w_force '
            '(m/s^2)^2/N^2], 3 numbers >= 0')
    declare(node, 'state_source', 'state', 'what x comes from: the plant\'s exact state, '
            'or estimator: a Kalman filter on sensors and the applied force (needs '
            'state_convention deflection: absolute heights cannot be observed)',
            choices=STATE_SOURCES)
    declare(node, 'process_noise', DEFAULT_PROCESS_NOISE,
            "the estimator's road model: intensity of the white noise that drives the road "
            'height (the road rate\'s) [m^2/s] (ISO 8608 class C at 20 m/s: 1.01e-3)',
            *PROCESS_NOISE_RANGE)
    declare(node, 'road_corner_frequency', DEFAULT_ROAD_CORNER,
            "the estimator's road model: corner of the road height's first-order shaping "
            '[rad/s] (2 pi n_min v; ISO 8608 n_min 0.011 cycles/m at 20 m/s: 1.38)',
            *ROAD_CORNER_RANGE)
    declare(node, 'sensor_noise', list(DEFAULT_SENSOR_NOISE),
            "the estimator's sensor noise std "
            '(body_acceleration [m/s^2], wheel_acceleration [m/s^2], '
            'suspension_deflection [m]); 3 numbers > 0')


def design_active(values) -> bool:
    """Whether K is designed by LQR (some Q entry and R above 0) rather than given."""
    return any(q > 0.0 for q in values['lqr_q_diag']) and values['lqr_r'] > 0.0


def discrete_design(values) -> bool:
    """Whether K is designed (``design_active``) at the plant's dt (``lqr_design: discrete``)."""
    return design_active(values) and values['lqr_design'] == 'discrete'


def designed_gains(values, dt: float) -> Parameter:
    """``gains`` as the LQR design of ``values`` gives them, a discrete one at the plant's ``dt``
    [s] (ValueError if it cannot)."""
    K = lqr_gains(vehicle_preset(values['vehicle']), values['lqr_q_diag'],
                  values['lqr_r'], parse_convention(values['state_convention']),
                  values['lqr_design'], dt)
    return Parameter('gains', Parameter.Type.DOUBLE_ARRAY, [float(k) for k in K])


def needs_design(names, values) -> bool:
    """Whether a request setting ``names`` must be given designed gains."""
    names = set(names)
    return 'gains' not in names and bool(names & set(DESIGN_INPUTS)) and design_active(values)


def check(values) -> str:
    """'' or why ``values`` (every parameter) cannot be used."""
    reason = (check_finite_array('gains', values['gains'], 4)
              or check_choice('state_convention', values['state_convention'], CONVENTIONS)
              or check_choice('vehicle', values['vehicle'], sorted(PRESETS))
              or check_choice('lqr_design', values['lqr_design'], LQR_DESIGNS)
              or check_finite_array('lqr_q_diag', values['lqr_q_diag'], 4))
    if not reason and min(values['lqr_q_diag']) < 0.0:
        reason = f"lqr_q_diag = {list(values['lqr_q_diag'])} must all be >= 0"
    return (reason or check_state_source(values['state_source'], values['state_convention'])
            or check_channels('sensor_noise', values['sensor_noise'], 0.0, strict=True)
            or check_law(values))


def check_law(values) -> str:
    """'' or why ``law`` and ``ride_weights`` cannot be used."""
    reason = check_choice('law', values['law'], LAWS)
    if reason:
        return reason
    try:
        check_ride_weights(list(values['ride_weights']))
    except (TypeError, ValueError) as exc:
        return str(exc)
    if values['law'] in DESIGNING_LAWS and values['state_source'] != 'state':
        return (f"law = {values['law']!r} needs state_source = 'state', not "
                f"{values['state_source']!r}: it feeds back the plant's exact state")
    horizon = values['mpc_horizon']
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
        return f'mpc_horizon = {horizon!r} must be a whole number of steps >= 1'
    travel = values['mpc_travel_limit']
    if not (math.isfinite(travel) and travel >= 0):
        return f'mpc_travel_limit = {travel!r} must be a finite number of metres >= 0 (0: none)'
    crossover, (low, high) = values['sh_add_crossover'], SH_ADD_CROSSOVER_RANGE
    if not (math.isfinite(crossover) and low <= crossover <= high):
        return f'sh_add_crossover = {crossover!r} must be within [{low:g}, {high:g}] Hz'
    late = values['mpc_time_limit']
    if not (math.isfinite(late) and late >= 0):
        return f'mpc_time_limit = {late!r} must be a finite number of seconds >= 0 (0: none)'
    return ''


def start_error(values, overridden) -> str:
    """'' or why the node cannot start with ``values``, ``overridden`` the names given at start:
    a request that names ``lqr_q_diag`` must be one a design can be made from, and gains are
    given or designed, not both."""
    reason = check(values) or set_error(values, overridden)
    if not reason and design_active(values) and 'gains' in overridden:
        reason = 'give either gains or lqr_q_diag/lqr_r, not both'
    return reason


def set_error(values, names) -> str:
    """'' or why a request setting ``names`` to reach ``values`` asks for no design it can get
    (``check_design_request``: e.g. Q > 0 with R = 0)."""
    if 'lqr_q_diag' in set(names):
        return check_design_request(values['lqr_q_diag'], values['lqr_r']) or ''
    return ''


def law_settings(values) -> LawSettings:
    """What the designing laws design from the car (``qc_controller.preview_feedback``)."""
    return LawSettings(values['law'], int(values['mpc_horizon']),
                       float(values['mpc_travel_limit']), float(values['mpc_time_limit']),
                       float(values['sh_add_crossover']))


def filter_settings(values) -> tuple:
    """The estimator's settings: vehicle, process noise, sensor noise, road corner."""
    return (vehicle_preset(values['vehicle']), values['process_noise'],
            values['sensor_noise'], values['road_corner_frequency'])
