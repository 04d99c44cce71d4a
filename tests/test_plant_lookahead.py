"""The plant's look-ahead, ROS-free (its supervisor): state k goes out with the road of steps
k+1..k+N exactly as the road sent it (right after state k-1 when that road is in), waits for
it, asks the road far enough ahead, and a noisy look-ahead is seeded; a look-ahead beyond
road_preview is refused naming both."""

import numpy as np
import pytest

from qc_model.vehicle import PHYSICAL_FIELDS
from qc_plant.plant_settings import settings_from
from qc_plant.supervisor import (
    EpisodeEnded,
    EpisodeSupervisor,
    PublishLookahead,
    PublishState,
    RequestRoad,
)

DT = 0.01
DT_NS = 10_000_000
STEPS = 10


def values(**changes):
    base = {'vehicle': 'table1', 'dt': DT, 'duration': STEPS * DT, 'real_time_factor': 0.0,
            'input_timeout': 2.0, 'divergence_limit': 10.0, 'autostart': False,
            'road_preview': 6, 'road_input': 'displacement', 'road_force_gain': 1.0,
            'force_limit': 0.0, 'actuator_time_constant': 0.0, 'tire_lift_off': False,
            'noise_std': [0.0] * 3, 'noise_bias': [0.0] * 3, 'noise_seed': 0,
            'lookahead_time': 0.03, 'lookahead_noise_std': 0.0, 'lookahead_noise_seed': 0,
            **{name: -1.0 for name in PHYSICAL_FIELDS}}
    return {**base, **changes}


def road(j):
    """An irregular road: height and rate of step j, nothing a formula would give back."""
    rng = np.random.default_rng(1000 + j)
    return float(rng.normal(0, 0.01)), float(rng.normal(0, 0.1))


def run_episode(road_first=False, **changes):
    """Run one episode, the road sent only as the plant asks for it (one sample at a time, or
    with ``road_first`` all it asked for before each force); returns the start report, the
    published states, the road requests, the end report and each step's look-ahead as shown
    ``{stamp: (heights, rates)}``, with the order of what went out."""
    sup = EpisodeSupervisor(settings_from(values(**changes)), new_episode_id=lambda: 'id')
    actions = sup.on_start('ahead', 0.0, peers_connected=True)
    started = actions[0].started
    states, requests, ended, sent, shown, order = [], [], [], 0, {}, []

    def take(new):
        for action in new:
            {PublishState: states, RequestRoad: requests, EpisodeEnded: ended}.get(
                type(action), []).append(action)
            if isinstance(action, (PublishState, PublishLookahead)) and \
                    action.lookahead is not None:
                assert action.stamp_ns not in shown, 'a look-ahead goes out once'
                shown[action.stamp_ns] = action.lookahead
            if isinstance(action, (PublishState, PublishLookahead)):
                order.append((type(action).__name__, action.stamp_ns))

    take(actions)
    for k in range(STEPS + 1):
        while (road_first or len(states) <= k) and sent <= requests[-1].request.until_step:
            take(sup.on_road(sent * DT_NS, *road(sent), 0.0))  # one sample at a time
            sent += 1
        if k < STEPS:
            assert len(states) == k + 1, f'state {k} waits for its look-ahead'
            take(sup.on_force(k * DT_NS, 10.0, 0.0))
    return started, states, requests, ended, shown, order


def test_each_state_goes_out_with_the_road_of_the_next_n_steps_bit_for_bit():
    started, states, requests, ended, shown, _ = run_episode()
    assert started.car['lookahead_steps'] == 3
    assert [s.stamp_ns for s in states] == [k * DT_NS for k in range(STEPS + 1)]
    for k, state in enumerate(states):
        heights, rates = state.lookahead
        assert list(heights) == [road(j)[0] for j in range(k + 1, k + 4)]
        assert list(rates) == [road(j)[1] for j in range(k + 1, k + 4)]
    # asked N samples further ahead, to the episode's last step plus N
    assert requests[0].request.until_step == 3 + 6
    assert requests[-1].request.until_step == STEPS + 3
    assert ended[0].report.steps == STEPS


def test_with_the_road_in_each_look_ahead_goes_out_right_after_the_state_before():
    _, states, _, ended, shown, order = run_episode(road_first=True)
    _, _, _, _, alone, _ = run_episode()
    assert sorted(shown) == sorted(alone) == [k * DT_NS for k in range(STEPS + 1)]
    for stamp, (heights, rates) in alone.items():  # the same road, bit for bit
        assert list(shown[stamp][0]) == list(heights) and list(shown[stamp][1]) == list(rates)
    # states 0 and 1 carry their own (the first goes out with the road, not after a step);
    # each later one went out just after the state before it
    assert [s.lookahead is not None for s in states] == [True, True] + [False] * (STEPS - 1)
    expected = [('PublishState', 0), ('PublishState', DT_NS)]
    for k in range(2, STEPS + 1):
        expected += [('PublishLookahead', k * DT_NS), ('PublishState', k * DT_NS)]
    assert order == expected and ended[0].report.steps == STEPS


def test_state_0_waits_for_its_look_ahead():
    sup = EpisodeSupervisor(settings_from(values()), new_episode_id=lambda: 'id')
    sup.on_start('wait', 0.0, peers_connected=True)
    out = [sup.on_road(j * DT_NS, *road(j), 0.0) for j in range(4)]
    assert out[:3] == [[], [], []]
    assert [type(a) for a in out[3]] == [PublishState]


def test_without_look_ahead_no_look_ahead_goes_out():
    started, states, _, _, shown, order = run_episode(road_first=True, lookahead_time=0.0)
    assert started.car['lookahead_steps'] == 0
    assert all(s.lookahead is None for s in states) and shown == {}
    assert {kind for kind, _ in order} == {'PublishState'}


def heights_of(shown):
    return np.array([shown[stamp][0] for stamp in sorted(shown)])


def test_a_noisy_look_ahead_is_seeded_and_centred_on_the_road():
    noisy_run = {'lookahead_noise_std': 0.002, 'lookahead_noise_seed': 7}
    _, exact_states, _, _, exact, _ = run_episode()
    _, noisy_states, _, _, noisy, _ = run_episode(**noisy_run)
    _, _, _, _, again, _ = run_episode(road_first=True, **noisy_run)
    _, _, _, _, other, _ = run_episode(lookahead_noise_std=0.002, lookahead_noise_seed=8)
    errors = heights_of(noisy) - heights_of(exact)
    # the same draws, in step order, whenever the road arrives
    np.testing.assert_array_equal(heights_of(again), heights_of(noisy))
    assert not np.array_equal(heights_of(other), heights_of(noisy))
    assert 0.001 < errors.std() < 0.004 and abs(errors.mean()) < 0.002
    for stamp in exact:  # rates exact
        np.testing.assert_array_equal(noisy[stamp][1], exact[stamp][1])
    # the states are those of the exact look-ahead: the noise is in what is shown only
    assert [n.positions for n in noisy_states] == [e.positions for e in exact_states]


@pytest.mark.parametrize('changes, words', [
    ({'lookahead_time': 0.07}, ['lookahead_time = 0.07', '7 samples', 'road_preview = 6']),
    ({'lookahead_time': -0.01}, ['lookahead_time = -0.01', '>= 0']),
    ({'lookahead_noise_std': -1.0}, ['lookahead_noise_std = -1.0', '>= 0'])])
def test_a_look_ahead_the_plant_cannot_show_is_refused_naming_it(changes, words):
    with pytest.raises(ValueError) as error:
        settings_from(values(**changes))
    assert all(word in str(error.value) for word in words), str(error.value)
