"""The preview law's pairing of a step's parts (ROS-free): a step is answered once its state,
its look-ahead and (with a lag) its applied force are in and a start report has given the car;
a start report that comes after an episode's first steps answers them; a new episode's state 0
waits for its own report; a plant that announces no car gets 0 N."""

from dataclasses import asdict

import pytest

from qc_common.episode import EpisodeStarted
from qc_controller.preview_feedback import PreviewFeedback
from qc_controller.preview_lq import design_preview_lq
from qc_model.vehicle import vehicle_preset

CAR = vehicle_preset('table1')
DT, STEPS, LAG = 0.002, 3, 0.01
WEIGHTS = (1e3, 1e4, 1e-6)
STATE = ((0.01, 0.005, 0.002), (0.1, -0.2, 0.0))
AHEAD = (0.003, 0.004, 0.006)


def started(name='e', lag=LAG, steps=STEPS):
    car = {'vehicle': asdict(CAR), 'force_limit': 0.0, 'actuator_time_constant': lag,
           'tire_lift_off': False, 'road_input': 'displacement', 'lookahead_steps': steps}
    return EpisodeStarted(name, DT, 1.0, 'id', car=car)


def expected(stamp_state=STATE, ahead=AHEAD, applied=50.0):
    design = design_preview_lq(CAR, DT, WEIGHTS, STEPS, LAG)
    (z1, z2, zr), (v1, v2, _) = stamp_state
    return design.force((z1, v1, z2, v2), zr, ahead, applied)


def feedback():
    errors = []
    made = PreviewFeedback(log=lambda _: None, error=errors.append)
    made.configure(list(WEIGHTS))
    return made, errors


def test_a_step_is_answered_once_whole():
    law, _ = feedback()
    assert law.on_started(started()) == []
    assert law.take(0, 'lookahead', AHEAD) is None
    assert law.take(0, 'state', STATE) is None  # the applied force is missing
    assert law.take(0, 'applied', 50.0) == pytest.approx(expected(), rel=1e-12)


def test_a_start_report_after_the_first_steps_answers_them():
    law, _ = feedback()
    for part, value in (('lookahead', AHEAD), ('applied', 50.0), ('state', STATE)):
        assert law.take(0, part, value) is None  # no car yet
    answered = law.on_started(started())
    assert answered == [(0, pytest.approx(expected(), rel=1e-12))]


def test_a_new_episodes_state_0_waits_for_its_own_report():
    law, _ = feedback()
    law.on_started(started())
    for stamp in (0, 2_000_000):
        for part, value in (('lookahead', AHEAD), ('applied', 50.0)):
            law.take(stamp, part, value)
        assert law.take(stamp, 'state', STATE) is not None
    for part, value in (('lookahead', AHEAD), ('applied', 50.0)):
        law.take(0, part, value)
    assert law.take(0, 'state', STATE) is None, 'the episode before ended: which car now?'
    assert law.on_started(started('next')) == [(0, pytest.approx(expected(), rel=1e-12))]


def test_without_a_lag_or_a_look_ahead_the_state_alone_is_answered():
    law, _ = feedback()
    law.on_started(started(lag=0.0, steps=0))
    design = design_preview_lq(CAR, DT, WEIGHTS, 0, 0.0)
    (z1, z2, zr), (v1, v2, _) = STATE
    assert law.take(0, 'state', STATE) == pytest.approx(
        design.force((z1, v1, z2, v2), zr), rel=1e-12)


def test_a_plant_that_announces_no_car_gets_0_n_and_a_reason():
    law, errors = feedback()
    law.on_started(EpisodeStarted('old', DT, 1.0, 'id'))
    assert law.take(0, 'state', STATE) == 0.0
    assert len(errors) == 1 and 'announces no car' in errors[0]


def test_the_end_report_gives_the_laws_own_count_of_steps_and_fallbacks():
    from qc_common.episode import EpisodeFinished, LawReport, Outcome, parse_status
    from qc_controller.preview_feedback import LawSettings

    law, errors = feedback()
    # a solve may take a microsecond at most: every step is late and takes the preview LQ
    law.configure(list(WEIGHTS), LawSettings('mpc', horizon=5, travel_limit=0.1,
                                             time_limit=1e-9))
    law.on_started(started('m'))
    forces = [law.take(k, part, value) for k in range(4)
              for part, value in (('lookahead', AHEAD), ('applied', 50.0), ('state', STATE))]
    answered = [f for f in forces if f is not None]
    assert len(answered) == 4
    assert answered[0] == pytest.approx(expected(), rel=1e-12)  # the preview LQ's force
    other = EpisodeFinished('another', Outcome.DONE, 3, 4, 0.006, 0.1)
    assert law.on_finished(other) is None
    report = law.on_finished(EpisodeFinished('m', Outcome.DONE, 3, 4, 0.006, 0.1))
    assert report == LawReport('m', 'id', 'mpc', 4, 4)
    assert parse_status(report.to_json()) == report
    assert any('4 of 4 steps' in e for e in errors)
    assert law.on_finished(EpisodeFinished('m', Outcome.DONE, 3, 4, 0.006, 0.1)) is None
