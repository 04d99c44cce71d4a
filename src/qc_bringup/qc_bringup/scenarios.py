"""The main job's roads and controllers: the paper's three roads on the physical car."""

from dataclasses import dataclass, field

from qc_controller.lqg import DEFAULT_SENSOR_NOISE

__all__ = ['CONTROLLERS', 'PLANT_IDEAL', 'ROADS', 'SENSOR_NOISE', 'TUNED', 'ControllerCase',
           'RoadCase', 'tuned_controller']


@dataclass(frozen=True)
class RoadCase:
    """A road, as ``road`` node parameters."""

    name: str
    parameters: dict


@dataclass(frozen=True)
class ControllerCase:
    """A controller, as ``controller`` node parameters, and the car it runs on: ``plant``
    holds the realistic options it changes from the ideal car (``PLANT_IDEAL``)."""

    name: str
    parameters: dict
    plant: dict = field(default_factory=dict)

    def plant_parameters(self) -> dict:
        """The plant's realistic options for this case: ideal, with this case's changes."""
        return {**PLANT_IDEAL, **self.plant}


ROADS = {
    # a 10 cm step: the wheel drops onto (or climbs) a ledge
    'pothole': RoadCase('pothole', {'profile': 'pothole', 'amplitude': 0.1, 'start_time': 0.5}),
    # a 10 cm speed breaker crossed in 0.5 s (about 3 m at 20 km/h)
    'bump': RoadCase('bump', {'profile': 'bump', 'amplitude': 0.1, 'length': 0.5,
                              'start_time': 0.5}),
    # a 2 cm undulation at 1 Hz, near the body's natural frequency (1.15 Hz)
    'rough': RoadCase('rough', {'profile': 'rough', 'amplitude': 0.02, 'frequency': 1.0,
                                'start_time': 0.5}),
}

_NO_DESIGN = {'lqr_q_diag': [0.0] * 4, 'lqr_r': 0.0}
_ON_STATE = {'state_source': 'state', 'law': 'state_feedback'}

PLANT_IDEAL = {'force_limit': 0.0, 'actuator_time_constant': 0.0, 'tire_lift_off': False,
               'noise_std': [0.0] * 3, 'noise_bias': [0.0] * 3, 'lookahead_time': 0.0,
               'actuator': 'active'}
"""The plant's realistic options, all off: the car every case runs on unless it says."""

SENSOR_NOISE = list(DEFAULT_SENSOR_NOISE)
"""The lqg case's sensors, std per channel [m/s^2, m/s^2, m]: the filter's default model."""

_LQR_ABSOLUTE = {**_ON_STATE, 'state_convention': 'absolute', 'lqr_q_diag': [1000.0] * 4,
                 'lqr_r': 1e-4}
_LQR_DEFLECTION = {**_LQR_ABSOLUTE, 'state_convention': 'deflection'}

CONTROLLERS = {
    'open_loop': ControllerCase('open_loop', {**_NO_DESIGN, **_ON_STATE, 'gains': [0.0] * 4,
                                              'state_convention': 'absolute'}),
    # Q = 1000 I, R = 1e-4 on the paper's absolute state (close to Abdussalam's K:
    # docs/paper_errata.md)
    'lqr_absolute': ControllerCase('lqr_absolute', _LQR_ABSOLUTE),
    # the same weights on suspension travel, body rate, tyre deflection, wheel rate
    'lqr_deflection': ControllerCase('lqr_deflection', _LQR_DEFLECTION),
    # the paper's LQR on an actuator that gives at most 2.5 kN (a car corner's is 2-4 kN)
    'lqr_saturated': ControllerCase('lqr_saturated', _LQR_ABSOLUTE, {'force_limit': 2500.0}),
    # lqr_deflection on a Kalman filter's estimate from noisy sensors (LQG): what the car can
    # really do without measuring heights
    'lqg': ControllerCase('lqg', {**_LQR_DEFLECTION, 'state_source': 'estimator',
                                  'sensor_noise': SENSOR_NOISE},
                          {'noise_std': SENSOR_NOISE}),
}

TUNED = 'tuned'
"""The controller the main job's tuning step finds (``--tune``): PSO-tuned gains as given."""


def tuned_controller(gains, state_convention: str, plant: dict = None,
                     ride_weights=None) -> ControllerCase:
    """The ``tuned`` case: ``gains`` (from a tuner result) on ``state_convention``, or with
    ``ride_weights`` law preview_lq, on the car it was tuned for (``plant``: the result's plant
    settings; their actuator, tyre and look-ahead)."""
    car = {name: (plant or {})[name] for name in ('force_limit', 'actuator_time_constant',
                                                  'tire_lift_off', 'lookahead_time',
                                                  'actuator', 'damping_range')
           if name in (plant or {})}
    if ride_weights is not None:
        return ControllerCase(TUNED, {**_NO_DESIGN, **_ON_STATE, 'law': 'preview_lq',
                                      'ride_weights': [float(w) for w in ride_weights]}, car)
    return ControllerCase(TUNED, {**_NO_DESIGN, **_ON_STATE, 'gains': [float(k) for k in gains],
                                  'state_convention': state_convention}, car)
