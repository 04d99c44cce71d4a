"""The plant's episode supervision, ROS-free, under a fake clock: every rule of contract
sections 5-6 that the plant node used to keep in its own fields."""

import numpy as np
import pytest
from support.plant_settings import DT, DT_NS
from support.plant_settings import plant_settings as settings
from support.reference_model import TABLE1, ExactStep, state_space

from qc_common.episode import MAX_EPISODE_NAME, Outcome
from qc_plant.supervisor import (
    NUDGE_AFTER,
    Dropped,
    EpisodeBegan,
    EpisodeEnded,
    EpisodeSupervisor,
    PublishState,
    RequestRoad,
    Resending,
)


def kinds(actions):
    return [type(a) for a in actions]


def supervisor(**changes):
    ids = iter(f'id{i}' for i in range(1, 100))
    return EpisodeSupervisor(settings(**changes), new_episode_id=lambda: next(ids))


def answer(sup, step, force, now, height=0.0):
    """Give step ``step`` its force and the road sample of step + 1; return the actions."""
    return (sup.on_road((step + 1) * DT_NS, height, 0.0, now)
            + sup.on_force(step * DT_NS, force, now))


def test_an_episode_runs_to_done_in_lock_step():
    sup = supervisor()
    actions = sup.on_start('first', 0.0, peers_connected=True)
    assert kinds(actions) == [EpisodeBegan, RequestRoad]
    began, request = actions
    assert began.started.episode == 'first' and began.started.episode_id == 'id1'
    assert (request.request.episode_id, request.request.dt_ns,
            request.request.until_step) == ('id1', DT_NS, 4)
    state0 = sup.on_road(0, 0.0, 0.0, 0.0)
    assert kinds(state0) == [PublishState] and state0[0].stamp_ns == 0 and state0[0].new
    published, requests, ended = [], [], []
    for k in range(10):
        for action in answer(sup, k, 100.0, 0.01 * k, height=0.05):
            {PublishState: published, RequestRoad: requests, EpisodeEnded: ended}[
                type(action)].append(action)
    assert [p.stamp_ns for p in published] == [k * DT_NS for k in range(1, 11)]
    # asked again whenever fewer than half the preview is left, never beyond the last step
    assert [r.request.until_step for r in requests] == [6, 8, 10]
    assert len(ended) == 1
    report = ended[0].report
    assert (report.episode, report.outcome, report.steps, report.states) == (
        'first', Outcome.DONE, 10, 11)
    assert report.sim_time == pytest.approx(0.1)
    # the states are the exact integration of the car under these inputs
    step = ExactStep(*state_space(**TABLE1), DT)
    expected, x = [], np.zeros(4)
    for k in range(10):
        x = step(x, 100.0, 0.0 if k == 0 else 0.05, 0.05)
        expected.append(x)
    received = np.array([[p.positions[0], p.velocities[0], p.positions[1], p.velocities[1]]
                         for p in published])
    np.testing.assert_allclose(received, expected, rtol=1e-9, atol=1e-15)
    assert sup.run is None and sup.on_force(10 * DT_NS, 0.0, 1.0) == []


def test_inputs_out_of_order_or_of_the_wrong_step_are_dropped():
    sup = supervisor()
    sup.on_start('e', 0.0, True)
    assert kinds(sup.on_force(0, 1.0, 0.0)) == [Dropped], 'no force before state 0'
    assert kinds(sup.on_road(DT_NS, 0.0, 0.0, 0.0)) == [Dropped], 'road 0 comes first'
    sup.on_road(0, 0.0, 0.0, 0.0)
    dropped = sup.on_force(DT_NS, 1.0, 0.0)
    assert kinds(dropped) == [Dropped] and 'expected 0 ns' in dropped[0].reason
    assert kinds(answer(sup, 0, 1.0, 0.0)) == [PublishState]


def test_a_start_waits_for_peers_then_times_out():
    sup = supervisor()
    assert sup.on_start('lonely', 0.0, peers_connected=False) == []
    assert sup.tick(1.0, False) == []
    assert kinds(sup.tick(1.5, True)) == [EpisodeBegan, RequestRoad], 'peers came in time'
    sup.on_stop('', 1.6)
    assert sup.on_start('lonely2', 2.0, False) == []
    [ended] = sup.tick(4.5, False)
    assert ended.report.outcome is Outcome.INPUT_TIMEOUT and ended.report.steps == 0
    assert 'not connected within 2 s' in ended.report.reason


def test_a_new_start_preempts_and_a_stop_ends_only_its_episode():
    sup = supervisor()
    sup.on_start('one', 0.0, True)
    sup.on_road(0, 0.0, 0.0, 0.0)
    actions = sup.on_start('two', 0.1, True)
    assert kinds(actions) == [EpisodeEnded, EpisodeBegan, RequestRoad]
    assert actions[0].report.episode == 'one' and actions[0].report.outcome is Outcome.PREEMPTED
    assert actions[2].request.episode_id == 'id2', 'the road starts over for the new episode'
    assert sup.on_stop('one', 0.2) == [], 'not the running episode'
    [stopped] = sup.on_stop('two', 0.3)
    assert stopped.report.outcome is Outcome.STOPPED and sup.run is None
    # a pending start is stopped (or preempted) before it ever runs
    sup.on_start('waiting', 1.0, False)
    [stopped] = sup.on_stop('', 1.1)
    assert stopped.report.episode == 'waiting' and stopped.report.steps == 0


def test_a_start_with_an_overlong_name_is_dropped_and_the_running_episode_goes_on():
    sup = supervisor()
    sup.on_start('one', 0.0, True)
    sup.on_road(0, 0.0, 0.0, 0.0)
    [dropped] = sup.on_start('x' * (MAX_EPISODE_NAME + 1), 0.1, True)
    assert isinstance(dropped, Dropped) and f'at most {MAX_EPISODE_NAME}' in dropped.reason
    assert len(dropped.reason) < 200, 'the name is not repeated in full'
    assert sup.run.name == 'one'
    assert kinds(sup.on_start('y' * MAX_EPISODE_NAME, 0.2, True)) == [
        EpisodeEnded, EpisodeBegan, RequestRoad]


def test_the_answer_to_a_preempted_episode_s_last_state_is_not_reported_as_dropped():
    sup = supervisor()
    sup.on_start('one', 0.0, True)
    sup.on_road(0, 0.0, 0.0, 0.0)
    for k in range(3):
        answer(sup, k, 1.0, 0.01 * k)
    sup.on_start('two', 0.1, True)  # preempts 'one' at step 3, its state 3 unanswered
    sup.on_road(0, 0.0, 0.0, 0.1)
    assert sup.on_force(3 * DT_NS, 1.0, 0.11) == [], 'late, and expected to be'
    [dropped] = sup.on_force(3 * DT_NS, 1.0, 0.12)  # a second one is a fault again
    assert isinstance(dropped, Dropped) and 'expected 0 ns' in dropped.reason
    assert kinds(answer(sup, 0, 1.0, 0.13)) == [PublishState], 'the new episode runs'


def test_no_progress_ends_the_episode_naming_the_missing_input():
    sup = supervisor()
    sup.on_start('e', 0.0, True)
    sup.on_road(0, 0.0, 0.0, 0.0)
    sup.on_road(DT_NS, 0.0, 0.0, 0.0)
    assert kinds(sup.tick(1.9, True)) in ([], [Resending, RequestRoad, PublishState])
    [ended] = sup.tick(2.1, True)
    assert ended.report.outcome is Outcome.INPUT_TIMEOUT
    assert ended.report.reason == 'no actuator force for step 0 within 2 s'


def test_step_0_is_sent_again_until_answered():
    sup = supervisor()
    sup.on_start('e', 0.0, True)
    assert sup.tick(NUDGE_AFTER - 0.01, True) == []
    assert kinds(sup.tick(NUDGE_AFTER + 0.01, True)) == [Resending, RequestRoad], \
        'no state 0 yet: only the road request'
    sup.on_road(0, 0.0, 0.0, 0.6)
    assert sup.tick(0.7, True) == [], 'not again before NUDGE_AFTER has passed'
    again = sup.tick(1.2, True)
    assert kinds(again) == [Resending, RequestRoad, PublishState]
    assert again[2].stamp_ns == 0 and not again[2].new
    answer(sup, 0, 0.0, 1.3)
    assert sup.tick(2.0, True) == [], 'step 0 is answered: nothing more is sent again'


def test_real_time_pacing_holds_a_ready_step_until_its_wall_time():
    sup = supervisor(real_time_factor=0.5, input_timeout=0.1)
    sup.on_start('paced', 0.0, True)
    sup.on_road(0, 0.0, 0.0, 10.0)  # state 0 at wall time 10: the pacing's origin
    assert answer(sup, 0, 0.0, 10.001) == [], 'held'
    assert sup.next_alarm() == pytest.approx(10.0 + DT / 0.5)
    assert sup.on_alarm(10.01) == []
    assert sup.tick(10.015, True) == [], 'a held step is progress, not a timeout'
    [state] = sup.on_alarm(10.02)
    assert state.stamp_ns == DT_NS and sup.next_alarm() is None
    answer(sup, 1, 0.0, 10.021)
    [stopped] = sup.on_stop('', 10.03)
    assert stopped.report.outcome is Outcome.STOPPED and sup.next_alarm() is None


def test_autostart_starts_one_episode_once_peers_connect_unless_asked_first():
    sup = supervisor(autostart=True)
    assert sup.tick(0.0, False) == []
    actions = sup.tick(0.1, True)
    assert kinds(actions) == [EpisodeBegan, RequestRoad]
    assert actions[0].started.episode == 'episode_1'
    sup.on_stop('', 0.2)
    assert sup.tick(0.3, True) == [], 'once only'
    asked = supervisor(autostart=True)
    asked.on_start('mine', 0.0, False)
    asked.on_stop('', 0.1)
    assert asked.tick(0.2, True) == []


def test_a_diverging_state_ends_the_episode_and_is_never_published_if_not_finite():
    sup = supervisor(divergence_limit=1e-3)
    sup.on_start('e', 0.0, True)
    sup.on_road(0, 0.0, 0.0, 0.0)
    actions = answer(sup, 0, 1e6, 0.0)
    assert kinds(actions) == [PublishState, EpisodeEnded]
    assert actions[1].report.outcome is Outcome.DIVERGED
    sup.on_start('overflow', 1.0, True)
    sup.on_road(0, 0.0, 0.0, 1.0)
    actions = answer(sup, 0, 1e308 * 10, 1.0)
    assert kinds(actions) == [EpisodeEnded] and actions[0].report.states == 1


def test_new_settings_apply_from_the_next_episode():
    sup = supervisor()
    sup.on_start('e', 0.0, True)
    sup.settings = settings(dt=0.002, duration=0.004)
    assert sup.run.dt_ns == DT_NS
    [_, began, _] = sup.on_start('f', 0.1, True)
    assert began.started.dt == pytest.approx(0.002) and sup.run.steps == 2


def sensor_reads(sup, steps, resends):
    """What the sensors read over an episode in which state 0 is sent again ``resends``
    times before it is answered."""
    sup.on_start('noisy', 0.0, peers_connected=True)
    reads = [a.read_sensors() for a in sup.on_road(0, 0.0, 0.0, 0.0)]
    for i in range(resends):
        reads += [a.read_sensors() for a in sup.tick(1.0 + i, peers_connected=True)
                  if isinstance(a, PublishState)]
    for k in range(steps):
        reads += [a.read_sensors() for a in answer(sup, k, 50.0, 10.0 + k, height=0.02)
                  if isinstance(a, PublishState)]
    return reads


def test_sensor_noise_is_seeded_and_a_resent_state_reads_the_same():
    noisy = {'noise_std': [0.5, 0.5, 1e-3], 'noise_bias': [0.1, 0.0, 0.0], 'noise_seed': 4}
    once = sensor_reads(supervisor(**noisy), 8, resends=0)
    thrice = sensor_reads(supervisor(**noisy), 8, resends=2)
    assert thrice[0] == thrice[1] == thrice[2]  # state 0 and its two copies
    assert thrice[2:] == once  # the noise of each step does not depend on the resends
    other_seed = sensor_reads(supervisor(**{**noisy, 'noise_seed': 5}), 8, resends=0)
    assert other_seed != once
    quiet = sensor_reads(supervisor(), 8, resends=0)
    # the error is bias + noise around the same true readings
    errors = np.array(once) - np.array(quiet)
    assert np.all(np.abs(errors[:, 2]) < 5e-3) and np.abs(errors[:, 0]).max() > 0.1


def _run_to_end(sup, name, forces, now=0.0):
    """Start ``name`` and answer every step with ``forces[k]``; return the end's actions."""
    sup.on_start(name, now, peers_connected=True)
    sup.on_road(0, 0.0, 0.0, now)
    actions = []
    for step, force in enumerate(forces):
        actions = answer(sup, step, force, now, height=0.01 * step)
    return actions


def test_a_trajectory_is_handed_over_once_the_last_state_has_its_force():
    sup = supervisor(duration=0.05)  # 5 steps, 6 states
    sup.collect_trajectories = True
    forces = [10.0, -20.5, 30.25, 1e-7, -3.0]
    ended = _run_to_end(sup, 'kept', forces)
    states = [a for a in ended if isinstance(a, PublishState)]
    assert kinds(ended)[-2:] == [PublishState, EpisodeEnded]  # no trajectory yet
    assert sup.on_force(4 * DT_NS, 99.0, 0.1) == []  # another stamp: not the last state's
    done = sup.on_force(5 * DT_NS, 7.5, 0.1)
    assert [type(a).__name__ for a in done] == ['TrajectoryDone']
    trajectory = done[0].trajectory
    rows = trajectory.array()
    assert trajectory.episode == 'kept' and rows.shape == (6, 8)
    np.testing.assert_array_equal(rows[:, 0], np.arange(6) * DT_NS)
    np.testing.assert_array_equal(rows[:, 7], forces + [7.5])
    assert tuple(rows[5, 1:4]) == states[-1].positions
    assert tuple(rows[5, 4:7]) == states[-1].velocities
    assert sup.on_force(5 * DT_NS, 7.5, 0.2) == [] and sup.tick(9.0, True) == []  # handed once


def test_a_trajectory_without_its_last_force_goes_after_the_wait_or_at_the_next_start():
    from qc_plant.trajectory import LAST_FORCE_WAIT_SEC

    sup = supervisor(duration=0.03)
    sup.collect_trajectories = True
    _run_to_end(sup, 'silent', [1.0, 2.0, 3.0], now=0.0)
    assert sup.tick(LAST_FORCE_WAIT_SEC * 0.9, True) == []
    late = sup.tick(LAST_FORCE_WAIT_SEC * 1.1, True)
    assert [type(a).__name__ for a in late] == ['TrajectoryDone']
    rows = late[0].trajectory.array()
    assert rows.shape == (4, 8) and np.isnan(rows[3, 7]) and not np.isnan(rows[:3]).any()
    _run_to_end(sup, 'first', [1.0, 2.0, 3.0], now=10.0)
    started = sup.on_start('second', 10.0, peers_connected=True)
    names = [type(a).__name__ for a in started]
    assert names[:2] == ['TrajectoryDone', 'EpisodeBegan']
    assert started[0].trajectory.episode == 'first'


def test_no_trajectory_unless_asked_at_the_start_or_for_an_unlimited_episode():
    for collect, duration in ((False, 0.03), (True, 0.0)):
        sup = supervisor(duration=duration)
        sup.collect_trajectories = collect
        forces = [1.0, 2.0, 3.0]
        actions = _run_to_end(sup, 'plain', forces)
        if duration == 0.0:
            actions = sup.on_stop('plain', 0.0)
        actions += sup.on_force(len(forces) * DT_NS, 4.0, 0.0) + sup.tick(5.0, True)
        assert 'TrajectoryDone' not in [type(a).__name__ for a in actions]
