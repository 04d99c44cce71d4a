"""The main job's roads and controllers: the paper's three roads on the physical car."""

from dataclasses import dataclass

__all__ = ['CONTROLLERS', 'ROADS', 'TUNED', 'ControllerCase', 'RoadCase', 'tuned_controller']


@dataclass(frozen=True)
class RoadCase:
    """A road, as ``road`` node parameters."""

    name: str
    parameters: dict


@dataclass(frozen=True)
class ControllerCase:
    """A controller, as ``controller`` node parameters."""

    name: str
    parameters: dict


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

CONTROLLERS = {
    'open_loop': ControllerCase('open_loop', {**_NO_DESIGN, 'gains': [0.0] * 4,
                                              'state_convention': 'absolute'}),
    # Q = 1000 I, R = 1e-4 on the paper's absolute state (close to Abdussalam's K:
    # docs/paper_errata.md)
    'lqr_absolute': ControllerCase('lqr_absolute', {'state_convention': 'absolute',
                                                    'lqr_q_diag': [1000.0] * 4,
                                                    'lqr_r': 1e-4}),
    # the same weights on suspension travel, body rate, tyre deflection, wheel rate
    'lqr_deflection': ControllerCase('lqr_deflection', {'state_convention': 'deflection',
                                                        'lqr_q_diag': [1000.0] * 4,
                                                        'lqr_r': 1e-4}),
}

TUNED = 'tuned'
"""The controller the main job's tuning step finds (``--tune``): PSO-tuned gains as given."""


def tuned_controller(gains, state_convention: str) -> ControllerCase:
    """The ``tuned`` case: ``gains`` (from a tuner result) on ``state_convention``."""
    return ControllerCase(TUNED, {**_NO_DESIGN, 'gains': [float(k) for k in gains],
                                  'state_convention': state_convention})
