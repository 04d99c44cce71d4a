"""Feedback on the estimated state, one sensor sample at a time (LQR + Kalman filter = LQG).

The controller with ``state_source: estimator`` hands each step's ``sensors`` and applied force
here. The sample time is read from the stamps (the plant's ``dt`` is the plant's), and a filter
is designed once per sample time, vehicle and noise model, then kept. A change of the filter's
settings applies from the next episode, like the plant's. Every episode starts from rest at
static equilibrium (contract section 6): state 0 is answered with the estimate 0 and no force,
and filtering starts at step 1, so every episode of one set-up is estimated alike. (On a road
whose height at time 0 is not 0, the tyre deflection at rest is -zr(0), which the filter learns
from the first samples.)
"""

from qc_controller.estimator import SteadyStateKalman, design_estimator
from qc_model.conventions import StateConvention
from qc_road.iso8608 import road_rate_intensity

__all__ = ['DEFAULT_PROCESS_NOISE', 'DEFAULT_SENSOR_NOISE', 'EstimatedFeedback', 'STATE_SOURCES',
           'check_state_source']

STATE_SOURCES = ('state', 'estimator')
"""What the controller's x comes from: the plant's exact ``state``, or this module's filter."""
DEFAULT_PROCESS_NOISE = road_rate_intensity('C', 20.0)
"""The filter's road-noise intensity [m^2/s]: ISO 8608 class C at 20 m/s."""
DEFAULT_SENSOR_NOISE = (0.05, 0.05, 5e-4)
"""The filter's sensor noise std [m/s^2, m/s^2, m]: MEMS accelerometers (about 0.05 m/s^2 over a
500 Hz band) and a 0.5 mm deflection sensor."""
_DESIGNS_KEPT = 16
"""Filter designs kept at most (one per set-up and sample time a node has run)."""


def check_state_source(state_source: str, state_convention: str, prefix: str = '') -> str:
    """'' if ``state_source`` can feed gains of ``state_convention``, else why not (parameter
    names with ``prefix``, e.g. the tuner's ``controller.``)."""
    if state_source not in STATE_SOURCES:
        return (f'{prefix}state_source = {state_source!r} is not allowed; allowed: '
                + ', '.join(map(repr, STATE_SOURCES)))
    if state_source == 'estimator' and state_convention != StateConvention.DEFLECTION.value:
        return (f"{prefix}state_source = 'estimator' needs state_convention = 'deflection', "
                f'not {state_convention!r}: absolute heights cannot be observed from '
                'accelerations and the suspension deflection')
    return ''


class EstimatedFeedback:
    """The filter's estimate for each sample of a node's episodes, in deflection coordinates."""

    def __init__(self):
        self._settings = None   # (vehicle, process_noise, sensor_noise, road_corner_frequency)
        self._designs = {}      # (settings, dt_ns) -> EstimatorDesign
        self._filter = None
        self._episode_settings = None
        self._last_stamp = None

    def configure(self, vehicle, process_noise: float, sensor_noise,
                  road_corner_frequency: float) -> None:
        """The filter's model from the next episode on: the car (VehicleParameters), road-noise
        intensity [m^2/s], sensor noise std (3) and road corner [rad/s]."""
        self._settings = (vehicle, float(process_noise), tuple(float(v) for v in sensor_noise),
                          float(road_corner_frequency))

    def check(self, vehicle, process_noise, sensor_noise, road_corner_frequency) -> None:
        """ValueError saying why these settings cannot be filtered (designed for 1 ms)."""
        settings = (vehicle, float(process_noise), tuple(float(v) for v in sensor_noise),
                    float(road_corner_frequency))
        self._design(settings, 1_000_000)

    def _design(self, settings, dt_ns):
        key = (settings, dt_ns)
        if key not in self._designs:
            if len(self._designs) >= _DESIGNS_KEPT:
                self._designs.pop(next(iter(self._designs)))
            self._designs[key] = design_estimator(settings[0], dt_ns * 1e-9, *settings[1:])
        return self._designs[key]

    def estimate(self, stamp_ns: int, measurement, previous_force: float):
        """The filter's state ``xi`` for the sample stamped ``stamp_ns``, or None for state 0
        (rest: estimate 0); ``previous_force`` [N] acted over the step that ended. ValueError
        if there is no filter for it (no state 0 seen, or a design that fails)."""
        if stamp_ns == 0:
            self._filter, self._last_stamp = None, 0
            self._episode_settings = self._settings
            return None
        if self._filter is None:
            if self._last_stamp is None:
                raise ValueError(f'sensors stamped {stamp_ns} ns before any state 0: the '
                                 'estimate starts with an episode')
            dt_ns, self._last_stamp = stamp_ns - self._last_stamp, stamp_ns
            self._filter = SteadyStateKalman(self._design(self._episode_settings, dt_ns))
            self._filter.reset()
        self._last_stamp = stamp_ns
        return self._filter.update(measurement, previous_force)
