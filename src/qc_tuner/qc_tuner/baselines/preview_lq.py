"""The preview LQ (``law: preview_lq``) as a design, and as the designs to beat on a car with
look-ahead. A design everywhere else in the tuner is a pair ``(gains, state_convention)``; a law
design is ``(PreviewDesign, PREVIEW_LQ)``, so the fits, the measurements and the comparison take
both alike. As baselines, its ``ride_weights`` are fitted on the comfort LQR's grid, once
seeing the road as far ahead as the car shows it (``preview_lq``) and once blind
(``discrete_comfort_lqr``: the lag-aware discrete comfort LQR, the best an engineer fits without
look-ahead). Fitted offline only: a law is measured on the plant's numerics."""

from dataclasses import dataclass
import functools

from qc_tuner.baselines.base import Baseline, fit_on_grid
from qc_tuner.baselines.comfort_lqr import COMFORT_LQR_GRID
from qc_tuner.baselines.laws import PREVIEW_LQ, is_law

__all__ = ['PREVIEW_LQ', 'PreviewDesign', 'PreviewLq', 'fit_preview_lq', 'is_law',
           'law_design_of']

@dataclass(frozen=True)
class PreviewDesign:
    """The preview LQ of ``ride_weights`` ``(w_travel, w_tyre, w_force)``, seeing the road as
    far ahead as the car's look-ahead (``sees_ahead``) or not at all."""

    ride_weights: tuple
    sees_ahead: bool = True

    def lookahead_steps(self, spec) -> int:
        """The road samples ahead it feeds forward on ``spec``'s car."""
        if not self.sees_ahead:
            return 0
        return round(spec.realistic.lookahead_time / spec.dt)

    def on(self, spec):
        """Its ``qc_controller.preview_lq.PreviewLQ`` on ``spec``'s car and sample time
        (ValueError if the cost has no stabilising solution)."""
        return _designed(spec.vehicle, spec.dt, tuple(self.ride_weights),
                         self.lookahead_steps(spec),
                         spec.realistic.actuator.actuator_time_constant)

    def parameters(self) -> dict:
        """What sets it on qc_controller (the plant's look-ahead decides how far it sees)."""
        return {'law': PREVIEW_LQ, 'ride_weights': [float(w) for w in self.ride_weights]}

    def described(self) -> dict:
        return {'law': PREVIEW_LQ, 'ride_weights': [float(w) for w in self.ride_weights],
                'sees_ahead': self.sees_ahead}


@functools.lru_cache(maxsize=4096)
def _designed(vehicle, dt, ride_weights, steps, lag):
    # one design for every road of a car (each road's episode asks for it)
    from qc_controller.preview_lq import design_preview_lq

    return design_preview_lq(vehicle, dt, ride_weights, steps, lag)


def law_design_of(parameters: dict):
    """The law design a candidate's ``{node: {parameter: value}}`` sets on qc_controller, or
    None if it sets none."""
    controller = (parameters or {}).get('controller', {})
    if controller.get('law') != PREVIEW_LQ:
        return None
    return PreviewDesign(tuple(float(w) for w in controller['ride_weights']))


def fit_preview_lq(cost, sees_ahead: bool, points: int = 5) -> dict:
    """The ride_weights of the least ``cost`` over ``COMFORT_LQR_GRID`` (``points`` per axis,
    then 3 per axis at a third of its step around the best), as ``fit_comfort_lqr`` fits."""

    def design(logs):
        return PreviewDesign(tuple(float(10.0 ** v) for v in logs), sees_ahead), PREVIEW_LQ
    best, best_cost = fit_on_grid(cost, design, COMFORT_LQR_GRID, points)
    chosen, _ = design(best)
    return {'gains': chosen, 'state_convention': PREVIEW_LQ,
            'parameters': dict(zip(('w_travel', 'w_tyre', 'w_force'), chosen.ride_weights)),
            'cost': float(best_cost)}


class PreviewLq(Baseline):
    """The fitted preview LQ, seeing ahead or blind; only for a car with look-ahead."""

    state_convention = PREVIEW_LQ
    space = 'ride_weights'
    fitted = True

    def __init__(self, sees_ahead: bool):
        self.sees_ahead = sees_ahead
        self.name = 'preview_lq' if sees_ahead else 'discrete_comfort_lqr'

    def applies(self, spec) -> bool:
        return spec.realistic.lookahead_time > 0 and spec.realistic.modelled_offline

    def fit(self, spec, design_cost, skyhook_bounds, coarse: bool = False) -> dict:
        return fit_preview_lq(design_cost, self.sees_ahead, points=3 if coarse else 5)
