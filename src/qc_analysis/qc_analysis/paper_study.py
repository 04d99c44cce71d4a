"""The paper's study as published (Agbroko & Ogunti 2023, ``docs/paper_errata.md``): its
model, its printed numbers, and the same figures computed from a run (ROS-free).

The printed numbers come from the ``paper_as_published`` car (masses 1000x, actuator on the
sprung mass only) with the "roads" as force inputs on the actuator's channel: a unit step for the
pot-hole (prescaled in closed loop so the body settles at 1), sin(t) for 0 <= t < pi for the
speed breaker and sin(t) for the rough road; and K = lqr(A, B, diag(1, 22, 1, 7), 1e-6/122.1343).
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy import signal

from qc_analysis.response_metrics import response_metrics
from qc_controller.lqr import lqr_gains
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile

__all__ = ['CASES', 'PRINTED', 'PRINTED_P', 'STATES', 'AsPublished', 'PaperCase', 'as_published',
           'long_response', 'paper_figures', 'steady_state_response']

STATES = ('DofSM', 'VofSM', 'DofUM', 'VofUM')  # x = [z1, z1', z2, z2']
Q_DIAG, R = (1.0, 22.0, 1.0, 7.0), 1e-6 / 122.1343
PRINTED_P = np.array([[14.2359, 9.0649, -39.1704, 0.241],
                      [9.0649, 170.4281, -3.8804, -8.5679],
                      [-39.1704, -3.8804, 447.5057, 0.0808],
                      [0.241, -8.5679, 0.0808, 133.863]])
PRINTED_GBEST = (66361.0, 43157.0, -477.0, -195.0)
ABDUSSALAM_K = (295.0, 3072.0, -25105.0, -2029.0)
PRINTED_POLES = {'open': (-0.0133 + 1.8286j, -0.0007 + 0.2274j),
                 'closed': (-0.1157 + 0.2239j, -0.0140 + 1.8286j)}

# Tables 3-8 as printed (None: the paper prints "-"); "trough" of Table 5's DofSM is printed
# without its sign.
_STEP = ('peak_time', 'settling_time', 'rise_time', 'trough_time', 'peak', 'trough',
         'steady_state')
_BUMP = ('peak_time', 'settling_time', 'trough_time', 'peak', 'trough')
_ROUGH = ('peak', 'trough', 'peak_time', 'trough_time', 'settling_time', 'steady_peak',
          'steady_trough')
COLUMNS = {'pothole': _STEP, 'bump': _BUMP, 'rough': _ROUGH}
PRINTED = {
    ('open', 'pothole'): (3, {
        'DofSM': (13.714, 7000, 6.835, 27.633, 1.2811e-4, 1.2443e-6, 6.428e-4),
        'VofSM': (6.736, 6666.67, None, 20.636, 1.4556e-5, -1.4423e-5, 0.0),
        'DofUM': (14.785, 4110.48, 6.553, 28.225, 1.0977e-5, 8.6790e-8, 5.257e-6),
        'VofUM': (7.977, 4509.3, None, 21.368, 1.11e-6, -1.368e-6, 0.0)}),
    ('open', 'bump'): (4, {
        'DofSM': (8.07, 7649.15, 22.28, 2.8643e-5, -2.84808e-5),
        'VofSM': (2.897, 7000, 15.253, 6.1656e-6, -6.50222e-6),
        'DofUM': (7.783, 5000, 22.535, 2.60477e-6, -2.55277e-6),
        'VofUM': (3.118, 4000, 15.295, 7.65148e-7, -7.71073e-7)}),
    ('open', 'rough'): (5, {
        'DofSM': (1.726e-5, 1.85952e-5, 5.33, 20.26, 5452.23, 3.81717e-6, -3.93e-6),
        'VofSM': (6.115e-6, -6.85539e-6, 2.8, 12.63, 4615, 3.64242e-6, -3.644e-6),
        'DofUM': (1.663e-6, -1.78517e-6, 4.68, 20.23, 5037.52, 4.34159e-7, -4.344e-7),
        'VofUM': (7.618e-7, -7.96102e-7, 3.33, 12.25, 4030.65, 4.41081e-7, -4.42e-7)}),
    ('closed', 'pothole'): (6, {
        'DofSM': (14.15, 37.38, 9.14, 28.46, 1.19805, 0.961823, 1.0),
        'VofSM': (5.32, 28.14, None, 19.58, 0.14246, -0.0279637, 0.0),
        'DofUM': (13.76, 38.28, 9.06, 28.82, 0.105052, 0.0820422, 0.0861087),
        'VofUM': (6.09, 27.06, None, 17.98, 0.014664, -0.00478997, 0.0)}),
    ('closed', 'bump'): (7, {
        'DofSM': (6.4, 48.5, 20.2, 1.47711e-5, -2.90677e-6),
        'VofSM': (2.5, 46.3, 11.6, 4.51939e-6, -2.10989e-6),
        'DofUM': (7.4, 40.9, 19.7, 1.38185e-6, -3.48323e-7),
        'VofUM': (3.0, 22.9, 11.6, 5.98633e-7, -3.81637e-7)}),
    ('closed', 'rough'): (8, {
        'DofSM': (1.1434e-5, -4.92813e-6, 4.44, 20.12, 29.56, 3.4257e-6, -3.44318e-6),
        'VofSM': (4.5348e-6, -4.36965e-6, 2.53, 12.24, 18.78, 3.37789e-6, -3.38388e-6),
        'DofUM': (1.18334e-6, -5.77131e-7, 4.5, 20.25, 29.2, 4.47008e-7, -4.40555e-7),
        'VofUM': (5.96112e-7, -5.84252e-7, 2.94, 12.33, 21.53, 4.96536e-7, -4.81141e-7)}),
}
FIGURE = {('open', 'pothole'): 11, ('open', 'bump'): 12, ('open', 'rough'): 13,
          ('closed', 'pothole'): 14, ('closed', 'bump'): 15, ('closed', 'rough'): 16}
PEAK_WINDOW = 40.0  # [s]: every peak and trough the paper prints lies before this


@dataclass(frozen=True)
class PaperCase:
    """One of the paper's six runs: loop ``open``/``closed`` on road ``pothole``/``bump``/
    ``rough``, as node parameters (road signal as a force input) and as an LTI model."""

    loop: str
    road: str

    @property
    def name(self) -> str:
        return f'paper_{self.loop}_{self.road}'

    def road_parameters(self) -> dict:
        # pot-hole: unit step at 0; speed breaker: sin(t) for 0 <= t < pi; rough: sin(t)
        return {'pothole': {'profile': 'pothole', 'amplitude': 1.0, 'start_time': 0.0},
                'bump': {'profile': 'bump', 'amplitude': 1.0, 'length': math.pi,
                         'start_time': 0.0},
                'rough': {'profile': 'rough', 'amplitude': 1.0,
                          'frequency': 1.0 / (2.0 * math.pi), 'start_time': 0.0}}[self.road]

    def force_gain(self, study) -> float:
        return study.prescale if (self.loop, self.road) == ('closed', 'pothole') else 1.0

    def gains(self, study):
        return study.gains if self.loop == 'closed' else np.zeros(4)


CASES = tuple(PaperCase(loop, road) for loop in ('open', 'closed')
              for road in ('pothole', 'bump', 'rough'))


@dataclass(frozen=True)
class AsPublished:
    """The as-published model: A, B (force on the sprung mass), the paper's K and prescale."""

    A: np.ndarray
    B: np.ndarray
    gains: np.ndarray
    prescale: float

    def closed_loop(self):
        return self.A - self.B @ self.gains[None, :]

    def lti(self, case: PaperCase):
        """``x' = A_case x + B g r``, all four states out."""
        A = self.closed_loop() if case.loop == 'closed' else self.A
        return signal.StateSpace(A, self.B * case.force_gain(self), np.eye(4), np.zeros((4, 1)))


def as_published() -> AsPublished:
    """The paper's model and its LQR (python-control), with the closed loop's prescale N so
    that ``u = N r - K x`` settles the body at r."""
    vehicle = vehicle_preset('paper_as_published')
    model = quarter_car(vehicle)
    gains = lqr_gains(vehicle, Q_DIAG, R)
    closed = model.A - model.B @ gains[None, :]
    dc = -np.linalg.solve(closed, model.B)[0, 0]
    return AsPublished(model.A, model.B, gains, 1.0 / dc)


def steady_state_response(study: AsPublished, case: PaperCase) -> np.ndarray:
    """G(j 1) of each state ``(4,)`` complex: its steady response to sin(t) is
    ``Im(G e^{jt})``."""
    A = study.closed_loop() if case.loop == 'closed' else study.A
    return np.linalg.solve(1j * np.eye(4) - A, study.B[:, 0] * case.force_gain(study))


def long_response(study: AsPublished, case: PaperCase, duration: float, dt: float):
    """States ``(n, 4)`` at times ``(n,)`` by scipy's lsim (for the long settling records)."""
    t = np.arange(0.0, duration + dt / 2, dt)
    road, _ = RoadProfile.from_parameters(case.road_parameters()).sample(t)
    _, y, _ = signal.lsim(study.lti(case), road, t, interp=True)
    return t, y


def paper_figures(case: PaperCase, t, y, long_t, long_y, study) -> dict:
    """The figures of ``COLUMNS[case.road]`` for each state, the way the paper reads them:
    peak = the largest value before ``PEAK_WINDOW``, trough = the smallest after it, rise =
    first reaching the final value (0-100 %), steady state = the final value; settling (2 %)
    and the steady sinusoid from the long record ``long_t``, ``long_y``. Where a lightly damped
    response has several near-equal extremes, the paper's is the first: so the peak is the
    first local maximum within 5 % of the window's largest, the trough the first local minimum
    after it within 5 % (of the peak-to-trough range) of the smallest after it."""
    out = {}
    window = t <= PEAK_WINDOW
    response = steady_state_response(study, case)
    amplitude = np.abs(response)
    for i, state in enumerate(STATES):
        yi, ti = y[window, i], t[window]
        k_peak = _first_extreme(yi, 1.0)
        k_trough = k_peak + _first_extreme(yi[k_peak:], -1.0)
        figures = {'peak': yi[k_peak], 'peak_time': ti[k_peak], 'trough': yi[k_trough],
                   'trough_time': ti[k_trough]}
        if case.road == 'rough':
            # settled once within 2 % of the steady amplitude of the steady sinusoid
            sinusoid = np.imag(response[i] * np.exp(1j * long_t))
            outside = np.nonzero(np.abs(long_y[:, i] - sinusoid) > 0.02 * amplitude[i])[0]
            figures['settling_time'] = (
                0.0 if not outside.size else math.nan if outside[-1] + 1 >= long_t.size
                else long_t[outside[-1] + 1])
            figures['steady_peak'], figures['steady_trough'] = amplitude[i], -amplitude[i]
        else:
            metrics = response_metrics(long_t, long_y[:, i])
            figures['settling_time'] = metrics.settling_time
            final = long_y[-1, i]
            figures['steady_state'] = final
            figures['rise_time'] = metrics.rise_time_0_100 if state.startswith('Dof') and \
                abs(final) > 1e-3 * np.abs(long_y[:, i]).max() else None
        out[state] = figures
    return out


def _first_extreme(y, sign) -> int:
    """Index of the first local extreme of ``sign * y`` within 5 % of its largest."""
    z = sign * np.asarray(y)
    best = int(np.argmax(z))
    level = z[best] - 0.05 * (z[best] - z.min())
    local = np.nonzero((z[1:-1] >= z[:-2]) & (z[1:-1] >= z[2:]) & (z[1:-1] >= level))[0] + 1
    return int(local[0]) if local.size and local[0] < best else best
