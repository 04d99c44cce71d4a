"""The plant's parameters (contract section 3): declared with descriptions, units and ranges,
and checked when set."""

from qc_common.params import declare
from qc_model.model import ROAD_INPUTS
from qc_model.ranges import (
    ACTUATOR_TIME_CONSTANT_RANGE,
    DIVERGENCE_LIMIT_RANGE,
    DT_RANGE,
    FORCE_LIMIT_RANGE,
    NOISE_SEED_RANGE,
    PLANT_DT,
    REAL_TIME_FACTOR_RANGE,
)
from qc_model.semi_active import ACTUATORS, DEFAULT_DAMPING_RANGE
from qc_model.vehicle import PHYSICAL_FIELDS, PRESETS
from qc_plant.lockstep import LockstepEpisode
from qc_plant.plant_settings import settings_from
from qc_plant.recording import DEFAULT_RECORD_TOPICS, check_record_bag, check_record_topics

__all__ = ['check_change', 'declare_plant_parameters']

_PHYSICAL_DESCRIPTIONS = {
    'sprung_mass': 'M1, body mass on this wheel [kg]',
    'unsprung_mass': 'M2, wheel mass [kg]',
    'suspension_stiffness': 'k1, suspension spring [N/m]',
    'tire_stiffness': 'k2, tyre stiffness [N/m]',
    'suspension_damping': 'b1, suspension damper [N s/m]',
    'tire_damping': 'b2, tyre damping [N s/m]',
}


def declare_plant_parameters(node):
    """Declare the plant's parameters on ``node`` (descriptions, units and ranges)."""
    declare(node, 'vehicle', 'table1', 'vehicle preset', choices=sorted(PRESETS))
    for name in PHYSICAL_FIELDS:
        declare(node, name, -1.0,
                _PHYSICAL_DESCRIPTIONS[name] + '; negative takes the preset value', -1.0, 1e9)
    declare(node, 'dt', PLANT_DT, 'integration step and sample time [s]', *DT_RANGE)
    declare(node, 'duration', 5.0, 'episode length [s]; 0 runs until stopped', 0.0, 1e6)
    declare(node, 'real_time_factor', 0.0,
            'sim seconds per wall second; 0 runs as fast as possible', *REAL_TIME_FACTOR_RANGE)
    declare(node, 'input_timeout', 5.0,
            'wall time to wait for the force or road sample of a step [s]', 0.01, 3600.0)
    declare(node, 'divergence_limit', 10.0,
            'largest |state| before an episode ends as diverged [m, m/s]',
            *DIVERGENCE_LIMIT_RANGE)
    declare(node, 'autostart', True,
            'start the first episode once a controller and a road are connected',
            read_only=True)
    declare(node, 'road_preview', 256,
            'road samples asked for ahead of the current step (asked again at half)', 1,
            LockstepEpisode.MAX_ROAD_AHEAD)
    declare(node, 'road_input', 'displacement',
            "how the road enters: displacement under the tyre, or force: the paper's "
            'reading, road_force_gain * road as a force on the actuator channel',
            choices=ROAD_INPUTS)
    declare(node, 'road_force_gain', 1.0, 'force per unit road signal with road_input '
            'force [N/unit] (a reference prescale)', -1e12, 1e12)
    declare(node, 'force_limit', 0.0,
            'largest applied actuator force [N]: the command is clipped to +-limit; 0 = none',
            *FORCE_LIMIT_RANGE)
    declare(node, 'actuator_time_constant', 0.0,
            'first-order lag of the applied force behind the clipped command [s]; 0 = none',
            *ACTUATOR_TIME_CONSTANT_RANGE)
    declare(node, 'tire_lift_off', False,
            'the tyre force never pulls: the wheel may leave the road')
    declare(node, 'actuator', 'active',
            'active: a force actuator beside the damper b1; semi_active: a controllable '
            'damper in place of b1, setting c = clip(-u / (z1\' - z2\'), damping_range) '
            '(actuator_time_constant is then its valve\'s lag)', choices=ACTUATORS)
    declare(node, 'damping_range', list(DEFAULT_DAMPING_RANGE),
            "[c_min, c_max] of the semi-active damper [N s/m], 0 < c_min <= c_max")
    declare(node, 'noise_std', [0.0, 0.0, 0.0],
            'sensor noise std per sensors channel (body_acceleration [m/s^2], '
            'wheel_acceleration [m/s^2], suspension_deflection [m]); 3 numbers >= 0')
    declare(node, 'noise_bias', [0.0, 0.0, 0.0],
            'sensor bias per sensors channel (same units); 3 finite numbers')
    declare(node, 'noise_seed', 0, 'seed of the sensor noise (each episode starts from it)',
            *NOISE_SEED_RANGE)
    declare(node, 'lookahead_time', 0.0,
            'road the plant shows the controller ahead of the wheel on road_lookahead [s] '
            '(N = round(lookahead_time / dt) samples, at most road_preview); 0 = off',
            0.0, 60.0)
    declare(node, 'lookahead_noise_std', 0.0,
            'std of the noise on each look-ahead height, drawn afresh each step [m] (a '
            'measured preview); 0 = exact', 0.0, 1.0)
    declare(node, 'lookahead_noise_seed', 0,
            'seed of the look-ahead noise (each episode starts from it)', *NOISE_SEED_RANGE)
    declare(node, 'record_bag', '',
            'new rosbag2 (mcap) bag directory the plant records the streams it publishes and '
            "takes into, bytes as on the wire; set while running to start a bag, '' to close "
            "it (during an episode: when it ends); '' = off")
    declare(node, 'record_topics', list(DEFAULT_RECORD_TOPICS),
            'topics record_bag records (relative names; read when a bag is opened)')


def check_change(values: dict, changed) -> str:
    """'' if the plant may take ``values`` (every parameter, after a set of those named in
    ``changed``), else why not; the bag's path and topics are checked only when changed (an
    open bag's path exists)."""
    try:
        settings_from(values)
    except ValueError as exc:
        return str(exc)
    return ((check_record_bag(values['record_bag']) if 'record_bag' in changed else '')
            or (check_record_topics(values['record_topics'])
                if 'record_topics' in changed else ''))
