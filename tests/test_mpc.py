"""The MPC (qc_controller.mpc) on OSQP: with no limit active its first move is the preview LQ's
(itself checked against python-control and scipy, tests/test_preview_lq.py); the force stays
within the actuator's limit; on the realistic car over a 0.12 m pot-hole, deeper than the
passive car can take within 0.15 m of travel, it keeps the travel within the limit on the
plant's exact step; a solve that cannot finish in time falls back to the preview LQ."""

import numpy as np
import pytest

from qc_controller.mpc import MpcLaw, MpcLimits
from qc_controller.preview_lq import design_preview_lq
from qc_model.exact_step import ActuatorTyreOptions, ExactStep
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile

CAR = vehicle_preset('table1')
DT, AHEAD, LAG = 0.004, 50, 0.01
WEIGHTS = (712.0, 4814.0, 4.6e-6)
NO_LIMITS = MpcLimits(0.0, 0.0, False)


def situations(count=5, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.normal(0, 0.01, 4), float(rng.normal(0, 0.01)),
               np.cumsum(rng.normal(0, 0.002, AHEAD)), float(rng.normal(0, 100)))


@pytest.mark.parametrize('lag', [0.0, LAG])
def test_with_no_limit_active_the_first_move_is_the_preview_lqs(lag):
    law = MpcLaw(CAR, DT, WEIGHTS, AHEAD, AHEAD, lag, NO_LIMITS)
    preview = design_preview_lq(CAR, DT, WEIGHTS, AHEAD, lag)
    for state, road, ahead, applied in situations():
        assert law.force(state, road, ahead, applied) == pytest.approx(
            preview.force(state, road, ahead, applied), rel=1e-4, abs=1e-3)
    assert law.fallbacks == 0


def test_the_force_stays_within_the_actuators_limit():
    limited = MpcLaw(CAR, DT, WEIGHTS, AHEAD, AHEAD, LAG, MpcLimits(150.0, 0.0, False))
    preview = design_preview_lq(CAR, DT, WEIGHTS, AHEAD, LAG)
    wanted = [abs(preview.force(*s)) for s in situations(8, seed=4)]
    given = [abs(limited.force(*s)) for s in situations(8, seed=4)]
    assert max(wanted) > 300.0  # the limit is active
    assert max(given) <= 150.0 * (1 + 1e-3)


def ride_over(force, steps_ahead):
    """Peak travel [m] and peak command [N] over a 0.12 m pot-hole on the realistic car, the
    controller seeing ``steps_ahead`` of road."""
    options = ActuatorTyreOptions(2000.0, LAG, True)
    road = RoadProfile('pothole', amplitude=0.12, start_time=0.5)
    steps = int(2.5 / DT)
    heights, _ = road.sample(np.arange(steps + 1 + steps_ahead) * DT)
    stepper = ExactStep(quarter_car(CAR), CAR, DT, options)
    x, applied, travel, command = np.zeros(4), 0.0, 0.0, 0.0
    for k in range(steps):
        u = force(x, heights[k], heights[k + 1:k + 1 + steps_ahead], applied)
        result = stepper.step(x, applied, u, heights[k], heights[k + 1])
        x, applied = result.state, result.applied_force
        travel, command = max(travel, abs(x[0] - x[2])), max(command, abs(u))
    return travel, command


def test_on_a_deep_pot_hole_it_keeps_the_travel_within_its_limit():
    passive, _ = ride_over(lambda *_: 0.0, 0)
    preview, _ = ride_over(design_preview_lq(CAR, DT, WEIGHTS, AHEAD, LAG).force, AHEAD)
    law = MpcLaw(CAR, DT, WEIGHTS, AHEAD, AHEAD, LAG, MpcLimits(2000.0, 0.15, True))
    travel, command = ride_over(law.force, AHEAD)
    assert passive > 0.16 and preview > 0.16  # neither plans for the limit
    assert travel <= 0.15 and command <= 2000.0 * (1 + 1e-3)
    assert law.fallbacks == 0


def test_a_solve_that_cannot_finish_in_time_falls_back_to_the_preview_lq():
    law = MpcLaw(CAR, DT, WEIGHTS, AHEAD, AHEAD, LAG, MpcLimits(2000.0, 0.15, True),
                 time_limit=1e-9)
    preview = design_preview_lq(CAR, DT, WEIGHTS, AHEAD, LAG)
    state, road, ahead, applied = next(situations())
    assert law.force(state, road, ahead, applied) == pytest.approx(
        preview.force(state, road, ahead, applied), rel=1e-12)
    assert law.fallbacks == 1


@pytest.mark.parametrize('horizon', [0, -3, 2.5, True])
def test_a_horizon_it_cannot_plan_over_is_refused(horizon):
    with pytest.raises(ValueError, match=r'mpc_horizon = .* must be a whole number of steps'):
        MpcLaw(CAR, DT, WEIGHTS, horizon, AHEAD, LAG)
