"""The offline backend's preview law (``LinearLaw.of_preview``: the look-ahead folded into one
feed-forward per step, vectorised over designs) against the controller's own answer step by
step on the plant's exact step, on the realistic car (force limit, lag, lift-off)."""

import numpy as np
import pytest

from qc_controller.preview_lq import design_preview_lq
from qc_model.exact_step import ActuatorTyreOptions, ExactStep
from qc_model.model import quarter_car
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.linear_law import LinearLaw
from qc_tuner.offline import simulate_law

CAR = vehicle_preset('table1')
OPTIONS = ActuatorTyreOptions(force_limit=1500.0, actuator_time_constant=0.01,
                              tire_lift_off=True)


def step_by_step(spec, design):
    """The episode as the nodes run it: the controller's ``force`` on each state and the road
    ahead, the plant's step."""
    steps, dt = spec.steps, spec.dt_ns * 1e-9
    heights, _ = spec.road.sample(np.arange(steps + 1 + design.lookahead_steps) * dt)
    stepper = ExactStep(quarter_car(CAR), CAR, dt, OPTIONS)
    x, applied, forces, states = np.zeros(4), 0.0, [], [np.zeros(4)]
    for k in range(steps + 1):
        ahead = heights[k + 1:k + 1 + design.lookahead_steps]
        forces.append(design.force(x, heights[k], ahead, applied))
        if k == steps:
            break
        result = stepper.step(x, applied, forces[-1], heights[k], heights[k + 1])
        x, applied = result.state, result.applied_force
        states.append(x)
    return np.array(states), np.array(forces)


@pytest.mark.parametrize('road', [RoadProfile('bump', amplitude=0.1, start_time=0.3),
                                  RoadProfile('iso8608', iso_class='D', speed=20.0, seed=3,
                                              start_time=0.0)])
def test_the_vectorised_preview_is_the_controllers_answer_step_by_step(road):
    spec = EpisodeSpec(vehicle=CAR, road=road, dt=0.004, duration=1.5,
                       realistic=RealisticSettings(OPTIONS))
    made = [design_preview_lq(CAR, 0.004, (1e3, 1e4, 1e-6), steps, 0.01)
            for steps in (0, 10, 50)]
    episodes = simulate_law(spec, LinearLaw.of_preview(spec, made))
    assert np.abs(episodes.force).max() > 100.0
    for column, design in enumerate(made):
        states, forces = step_by_step(spec, design)
        np.testing.assert_allclose(episodes.force[:, column], forces, rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(episodes.states[:, :, column], states, rtol=1e-9,
                                   atol=1e-12)
