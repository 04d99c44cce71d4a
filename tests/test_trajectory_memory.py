"""The plant's kept trajectory, ROS-free (issue 33, item 16): its rows are the floats given,
bit for bit, in an array made for the episode's states (64 B each, not a list of tuples), and an
episode of more steps than ``MAX_TRAJECTORY_STEPS`` keeps none, saying so at its start and in
its end report."""

import tracemalloc

import numpy as np
import pytest
from support.plant_settings import DT, DT_NS
from support.plant_settings import plant_settings as settings

from qc_common.trajectory_msg import COLUMNS, read_trajectory, trajectory_message
from qc_plant.supervisor import EpisodeBegan, EpisodeEnded, EpisodeSupervisor, TrajectoryDone
from qc_plant.trajectory import (
    LAST_FORCE_WAIT_SEC,
    MAX_TRAJECTORY_ROWS,
    MAX_TRAJECTORY_STEPS,
    ROW_BYTES,
    EpisodeTrajectory,
    trajectory_not_kept,
)

# floats whose bits a conversion could change: signed zero, the smallest subnormal, the largest
# double, a stamp at 2^52 ns
AWKWARD = [(0, (-0.0, 5e-324, 1.7976931348623157e308), (0.1, -0.2, 1 / 3)),
           (2 ** 52, (1e-300, -1e300, 2.5e-17), (-0.0, 0.0, -5e-324)),
           (7 * DT_NS, (0.05, 0.049999999999999996, 0.05), (3.0, -3.0, 1e-7))]


def bits(rows):
    return np.ascontiguousarray(rows, dtype=np.float64).view(np.uint64)


def test_the_rows_are_the_floats_given_bit_for_bit_with_nan_where_no_force_came():
    trajectory = EpisodeTrajectory('awkward', len(AWKWARD))
    forces = [-0.0, 1e308]
    for stamp, positions, velocities in AWKWARD:
        trajectory.add_state(stamp, positions, velocities)
    for force in forces:
        trajectory.add_force(force)
    assert not trajectory.complete and trajectory.last_stamp_ns == 7 * DT_NS
    expected = np.array([(stamp, *positions, *velocities, force) for
                         (stamp, positions, velocities), force in
                         zip(AWKWARD, forces + [np.nan])])
    rows = trajectory.array()
    assert rows.shape == (3, len(COLUMNS))
    np.testing.assert_array_equal(bits(rows), bits(expected))
    # and so is the message made of them
    episode, sent = read_trajectory(trajectory_message(trajectory.episode, rows))
    assert episode == 'awkward'
    np.testing.assert_array_equal(bits(sent), bits(expected))


def test_a_force_fills_the_earliest_state_without_one_and_none_goes_beyond_the_states():
    trajectory = EpisodeTrajectory('forces', 4)
    assert trajectory.complete and trajectory.last_stamp_ns is None
    assert trajectory.array().shape == (0, len(COLUMNS))
    trajectory.add_force(9.0)  # before any state: no state to take it
    trajectory.add_state(0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    trajectory.add_state(DT_NS, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    trajectory.add_force(1.5)
    assert np.isnan(trajectory.array()[1, 7]) and not trajectory.complete
    trajectory.add_force(-2.5)
    trajectory.add_force(99.0)  # every state has its force
    assert trajectory.complete
    assert trajectory.array()[:, 7].tolist() == [1.5, -2.5]


def test_the_rows_handed_out_cannot_be_written():
    trajectory = EpisodeTrajectory('read only', 2)
    trajectory.add_state(0, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    rows = trajectory.array()
    with pytest.raises(ValueError):
        rows[0, 1] = 0.0
    assert trajectory.array()[0, 1] == 1.0


def test_a_trajectory_holds_no_more_states_than_it_was_made_for():
    trajectory = EpisodeTrajectory('full', 1)
    trajectory.add_state(0, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    with pytest.raises(IndexError, match='full'):
        trajectory.add_state(DT_NS, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    with pytest.raises(ValueError, match=str(MAX_TRAJECTORY_ROWS)):
        EpisodeTrajectory('too long', MAX_TRAJECTORY_ROWS + 1)


def test_a_kept_state_takes_its_row_and_no_more():
    # a list of tuples took ~360 B per state (issue 33): 138 -> 251 MB in 80 s of an episode
    states = 50_000
    tracemalloc.start()
    try:
        trajectory = EpisodeTrajectory('long', states)
        for k in range(states):
            trajectory.add_state(k * DT_NS, (k * 1e-6, -k * 1e-6, 0.01), (0.1, 0.2, k * 1e-3))
            trajectory.add_force(k * 0.5)
        held, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert ROW_BYTES == 8 * len(COLUMNS) == 64
    assert peak <= states * ROW_BYTES + 16_384, f'{peak / states:.0f} B per state'
    assert trajectory.array().shape == (states, len(COLUMNS)) and trajectory.complete


def test_the_bound_is_on_the_steps_of_an_episode_and_admits_every_tuning_episode():
    from qc_model.ranges import TUNING_STEPS_MAX

    assert MAX_TRAJECTORY_STEPS >= TUNING_STEPS_MAX
    assert MAX_TRAJECTORY_ROWS == MAX_TRAJECTORY_STEPS + 1  # states 0 .. steps
    assert trajectory_not_kept(MAX_TRAJECTORY_STEPS) == ''
    why = trajectory_not_kept(MAX_TRAJECTORY_STEPS + 1)
    assert why == (f'episode_trajectory not kept: {MAX_TRAJECTORY_STEPS + 1} steps, more than '
                   f'the {MAX_TRAJECTORY_STEPS} (128 MB) one episode may keep; none is sent')


# the supervisor

def episode_of(steps):
    """A supervisor whose episodes read their trajectory and run ``steps`` steps."""
    plant = settings(duration=steps * DT)
    assert plant.steps == steps
    sup = EpisodeSupervisor(plant, new_episode_id=lambda: 'id')
    sup.collect_trajectories = True
    return sup


def run_two_steps_and_stop(sup, name):
    """Start ``name``, run steps 0 and 1, stop it and answer its last state; the actions."""
    actions = sup.on_start(name, 0.0, peers_connected=True) + sup.on_road(0, 0.0, 0.0, 0.0)
    for k in range(2):
        actions += sup.on_road((k + 1) * DT_NS, 0.0, 0.0, 0.0)
        actions += sup.on_force(k * DT_NS, 10.0 * k, 0.0)
    return (actions + sup.on_stop(name, 0.1) + sup.on_force(2 * DT_NS, 5.0, 0.1)
            + sup.tick(0.1 + 2 * LAST_FORCE_WAIT_SEC, True))


def test_an_episode_beyond_the_bound_says_so_at_its_start_and_end_and_keeps_none():
    steps = MAX_TRAJECTORY_STEPS + 1
    sup = episode_of(steps)
    actions = run_two_steps_and_stop(sup, 'long')
    began = next(a for a in actions if isinstance(a, EpisodeBegan))
    report = next(a for a in actions if isinstance(a, EpisodeEnded)).report
    assert began.trajectory_not_kept == trajectory_not_kept(steps) != ''
    assert report.reason == f'stop requested; {trajectory_not_kept(steps)}'
    assert report.states == 3
    assert not [a for a in actions if isinstance(a, TrajectoryDone)]
    # the next episode, within the bound, keeps its own and says nothing of the one before
    sup.settings = settings(duration=5 * DT)
    actions = run_two_steps_and_stop(sup, 'short')
    assert next(a for a in actions if isinstance(a, EpisodeEnded)).report.reason == \
        'stop requested'
    assert [a.trajectory.episode for a in actions if isinstance(a, TrajectoryDone)] == ['short']


def test_an_episode_at_the_bound_keeps_its_trajectory_and_its_end_report_says_nothing_of_it():
    # the array is made for the bound's states, filled for 3
    actions = run_two_steps_and_stop(episode_of(MAX_TRAJECTORY_STEPS), 'at the bound')
    began = next(a for a in actions if isinstance(a, EpisodeBegan))
    report = next(a for a in actions if isinstance(a, EpisodeEnded)).report
    done = [a for a in actions if isinstance(a, TrajectoryDone)]
    assert began.trajectory_not_kept == '' and report.reason == 'stop requested'
    assert len(done) == 1
    rows = done[0].trajectory.array()
    assert rows.shape == (3, len(COLUMNS)) and rows[:, 7].tolist() == [0.0, 10.0, 5.0]
