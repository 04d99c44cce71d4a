"""The plant's settings for ROS-free tests of its supervision: the node's defaults for a
short, unpaced episode of dt ``DT``, with ``changes``."""

from qc_model.vehicle import PHYSICAL_FIELDS
from qc_plant.plant_settings import settings_from

DT = 0.01
DT_NS = 10_000_000


def plant_settings(**changes):
    values = {'vehicle': 'table1', 'dt': DT, 'duration': 0.1, 'real_time_factor': 0.0,
              'input_timeout': 2.0, 'divergence_limit': 10.0, 'autostart': False,
              'road_preview': 4, 'road_input': 'displacement', 'road_force_gain': 1.0,
              'force_limit': 0.0, 'actuator_time_constant': 0.0, 'tire_lift_off': False,
              'noise_std': [0.0] * 3, 'noise_bias': [0.0] * 3, 'noise_seed': 0,
              **{name: -1.0 for name in PHYSICAL_FIELDS}}
    values.update(changes)
    return settings_from(values)
