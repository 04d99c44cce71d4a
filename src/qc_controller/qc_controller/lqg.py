"""Feedback on the estimated state, one sensor sample at a time (LQR + Kalman filter = LQG).

The controller with ``state_source: estimator`` hands each step's ``sensors`` and applied force
here. The sample time is read from the stamps (the plant's ``dt`` is the plant's), and a filter
is designed once per sample time, vehicle and noise model. Every episode starts from rest at
static equilibrium (contract section 6), a state the filter knows exactly: state 0 is answered
with the estimate 0 and no force, and filtering starts at step 1, so every episode of one set-up
is estimated alike.
"""

from qc_controller.estimator import SteadyStateKalman, design_estimator
from qc_model.vehicle import VehicleParameters

__all__ = ['DEFAULT_PROCESS_NOISE', 'DEFAULT_SENSOR_NOISE', 'EstimatedFeedback', 'STATE_SOURCES']

STATE_SOURCES = ('state', 'estimator')
"""What the controller's x comes from: the plant's exact ``state``, or this module's filter."""

DEFAULT_PROCESS_NOISE = 1e-3
"""The filter's road-rate intensity [m^2/s]: about ISO 8608 class C at 20 m/s (1.01e-3,
``qc_road.iso8608.road_rate_intensity``)."""
DEFAULT_SENSOR_NOISE = (0.05, 0.05, 5e-4)
"""The filter's sensor noise std [m/s^2, m/s^2, m]: MEMS accelerometers (about 0.05 m/s^2 over a
500 Hz band) and a 0.5 mm deflection sensor."""


class EstimatedFeedback:
    """``u = -K x_hat`` with ``x_hat`` the filter's estimate in deflection coordinates.

    Parameters
    ----------
    vehicle : VehicleParameters
        The car the filter models.
    process_noise : float
        Intensity W of the white noise driving the road model [m^2/s].
    sensor_noise : sequence of 3 floats
        Sensor noise std per channel [m/s^2, m/s^2, m].
    road_corner_frequency : float
        Corner of the road model's shaping filter [rad/s].
    """

    def __init__(self, vehicle: VehicleParameters, process_noise: float, sensor_noise,
                 road_corner_frequency: float):
        self.vehicle = vehicle
        self.process_noise = float(process_noise)
        self.sensor_noise = tuple(float(v) for v in sensor_noise)
        self.road_corner_frequency = float(road_corner_frequency)
        self._filters = {}      # dt_ns -> SteadyStateKalman
        self._filter = None
        self._last_stamp = None

    def check(self, dt: float = 0.001) -> None:
        """Design for ``dt`` [s]; ValueError says why the set-up cannot be filtered."""
        self._design(dt)

    def _design(self, dt):
        return design_estimator(self.vehicle, dt, self.process_noise, self.sensor_noise,
                                self.road_corner_frequency)

    def estimate(self, stamp_ns: int, measurement, previous_force: float):
        """The filter's state ``xi`` for the sample stamped ``stamp_ns``, or None for
        state 0 (rest: estimate 0); ``previous_force`` [N] acted over the step that ended."""
        if stamp_ns == 0:
            self._filter, self._last_stamp = None, 0
            return None
        if self._filter is None:
            if self._last_stamp is None:
                raise ValueError(f'sensors stamped {stamp_ns} ns before any state 0: the '
                                 'estimate starts with an episode')
            dt_ns = stamp_ns - self._last_stamp
            if dt_ns not in self._filters:
                self._filters[dt_ns] = SteadyStateKalman(self._design(dt_ns * 1e-9))
            self._filter = self._filters[dt_ns]
            self._filter.reset()
        self._last_stamp = stamp_ns
        return self._filter.update(measurement, previous_force)
