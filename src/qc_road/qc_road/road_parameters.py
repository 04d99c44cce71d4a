"""The road's ROS parameters, declared the same way by every node that sets a road (the ``road``
node itself, and the tuner as ``road.*``)."""

from dataclasses import fields

from qc_common.params import declare
from qc_road.iso8608 import CLASSES
from qc_road.profiles import PROFILES, RoadProfile

__all__ = ['ROAD_FIELDS', 'declare_road_parameters', 'road_from_parameters']

ROAD_FIELDS = tuple(f.name for f in fields(RoadProfile))

_DESCRIPTIONS = {
    'profile': ('road profile', None, None),
    'amplitude': ('height of the step, bump or sine [m]', -1.0, 1.0),
    'start_time': ('sim time the wheel meets the feature [s]', 0.0, 1e6),
    'length': ('time the wheel takes over the bump [s]', 1e-3, 100.0),
    'frequency': ('frequency of the rough road [Hz]', 0.0, 1000.0),
    'iso_class': ('ISO 8608 road class', None, None),
    'speed': ('vehicle speed over the ISO 8608 road [m/s]', 0.1, 200.0),
    'seed': ('seed of the ISO 8608 road (same seed, same road everywhere)', 0, 2 ** 31 - 1),
    'spatial_frequency_min': ('lowest spatial frequency of the ISO 8608 road [cycles/m]',
                              1e-4, 1e3),
    'spatial_frequency_max': ('highest spatial frequency of the ISO 8608 road [cycles/m]',
                              1e-4, 1e3),
    'file': ('recorded road: CSV (time,height or distance,height) or bag', None, None),
}
_CHOICES = {'profile': PROFILES, 'iso_class': tuple(CLASSES)}


def declare_road_parameters(node, prefix: str = '') -> None:
    """Declare one parameter per RoadProfile field, named ``prefix + field``, with its default,
    description and range."""
    default = RoadProfile()
    for name in ROAD_FIELDS:
        text, low, high = _DESCRIPTIONS[name]
        declare(node, prefix + name, getattr(default, name), text, low, high,
                choices=_CHOICES.get(name))


def road_from_parameters(values: dict, prefix: str = '') -> RoadProfile:
    """The RoadProfile of parameter ``values`` named ``prefix + field``; ValueError if bad."""
    return RoadProfile.from_parameters({name[len(prefix):]: value
                                        for name, value in values.items()
                                        if name.startswith(prefix)})
