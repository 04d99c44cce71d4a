"""The plant's look-ahead, ROS-free (its supervisor): state k goes out with the road of steps
k+1..k+N exactly as the road sent it, waits for it, asks the road far enough ahead, and a noisy
look-ahead is seeded; a look-ahead beyond road_preview is refused naming both."""

import numpy as np
import pytest

from qc_model.vehicle import PHYSICAL_FIELDS
from qc_plant.plant_settings import settings_from
from qc_plant.supervisor import EpisodeEnded, EpisodeSupervisor, PublishState, RequestRoad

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


def run_episode(**changes):
    """Run one episode, the road sent only as the plant asks for it; returns the published
    states, the road requests and the end report."""
    sup = EpisodeSupervisor(settings_from(values(**changes)), new_episode_id=lambda: 'id')
    actions = sup.on_start('ahead', 0.0, peers_connected=True)
    started = actions[0].started
    states, requests, ended, sent = [], [], [], 0

    def take(new):
        for action in new:
            {PublishState: states, RequestRoad: requests, EpisodeEnded: ended}.get(
                type(action), []).append(action)

    take(actions)
    for k in range(STEPS + 1):
        while len(states) <= k and sent <= requests[-1].request.until_step:
            take(sup.on_road(sent * DT_NS, *road(sent), 0.0))  # one sample at a time
            sent += 1
        if k < STEPS:
            assert len(states) == k + 1, f'state {k} waits for its look-ahead'
            take(sup.on_force(k * DT_NS, 10.0, 0.0))
    return started, states, requests, ended


def test_each_state_goes_out_with_the_road_of_the_next_n_steps_bit_for_bit():
    started, states, requests, ended = run_episode()
    assert started.car['lookahead_steps'] == 3
    assert [s.stamp_ns for s in states] == [k * DT_NS for k in range(STEPS + 1)]
    for k, state in enumerate(states):
        heights, rates = state.lookahead
        assert heights == tuple(road(j)[0] for j in range(k + 1, k + 4))
        assert rates == tuple(road(j)[1] for j in range(k + 1, k + 4))
    # asked N samples further ahead, to the episode's last step plus N
    assert requests[0].request.until_step == 3 + 6
    assert requests[-1].request.until_step == STEPS + 3
    assert ended[0].report.steps == STEPS


def test_state_0_waits_for_its_look_ahead():
    sup = EpisodeSupervisor(settings_from(values()), new_episode_id=lambda: 'id')
    sup.on_start('wait', 0.0, peers_connected=True)
    out = [sup.on_road(j * DT_NS, *road(j), 0.0) for j in range(4)]
    assert out[:3] == [[], [], []]
    assert [type(a) for a in out[3]] == [PublishState]


def test_without_look_ahead_no_look_ahead_goes_out():
    started, states, _, _ = run_episode(lookahead_time=0.0)
    assert started.car['lookahead_steps'] == 0
    assert all(s.lookahead is None for s in states)


def test_a_noisy_look_ahead_is_seeded_and_centred_on_the_road():
    _, exact, _, _ = run_episode()
    _, noisy, _, _ = run_episode(lookahead_noise_std=0.002, lookahead_noise_seed=7)
    _, again, _, _ = run_episode(lookahead_noise_std=0.002, lookahead_noise_seed=7)
    _, other, _, _ = run_episode(lookahead_noise_std=0.002, lookahead_noise_seed=8)
    errors = np.array([n.lookahead[0] for n in noisy]) - np.array([e.lookahead[0]
                                                                   for e in exact])
    assert [a.lookahead for a in again] == [n.lookahead for n in noisy]
    assert [o.lookahead for o in other] != [n.lookahead for n in noisy]
    assert 0.001 < errors.std() < 0.004 and abs(errors.mean()) < 0.002
    assert [n.lookahead[1] for n in noisy] == [e.lookahead[1] for e in exact]  # rates exact
    # the states are those of the exact look-ahead: the noise is in what is shown only
    assert [n.positions for n in noisy] == [e.positions for e in exact]


@pytest.mark.parametrize('changes, words', [
    ({'lookahead_time': 0.07}, ['lookahead_time = 0.07', '7 samples', 'road_preview = 6']),
    ({'lookahead_time': -0.01}, ['lookahead_time = -0.01', '>= 0']),
    ({'lookahead_noise_std': -1.0}, ['lookahead_noise_std = -1.0', '>= 0'])])
def test_a_look_ahead_the_plant_cannot_show_is_refused_naming_it(changes, words):
    with pytest.raises(ValueError) as error:
        settings_from(values(**changes))
    assert all(word in str(error.value) for word in words), str(error.value)
