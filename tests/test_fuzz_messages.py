"""Message fuzzing at the plant, the road and the clients: malformed ``road_profile`` samples
(the test plays the road), garbage road requests and episode messages, random start/stop
storms. Nothing non-finite is ever published, every episode ends with a named outcome, and the
episodes left to run to the end equal an independent exact integration."""

import json
import re

import numpy as np
from std_msgs.msg import String
from support.episodes import LQR_K, POTHOLE, assert_matches_exact_integration

from qc_client.sil_client import SilClient
from qc_common import topics
from qc_common.cdr import JointStateLayout, decode_joint_state
from qc_common.episode import EpisodeFinished, Outcome, parse_road_request, parse_status
from qc_common.qos import EPISODE_QOS, STREAM_PUBLISHER_QOS, STREAM_QOS

RNG_SEED = 20261215


def road_height(stamp_ns):
    return 0.1 if stamp_ns * 1e-9 >= POTHOLE['start_time'] - 1e-12 else 0.0


def test_malformed_road_samples_never_enter_the_state(start_node, ros_node):
    """Before each good sample the test's road sends six bad ones: NaN, wrong names, another
    episode's id, the previous sample again, a sample from the future, and garbage bytes."""
    plant = start_node('qc_plant', 'plant', ['--ros-args', '-p', 'autostart:=false', '-p',
                                             'duration:=0.5'])
    start_node('qc_controller', 'controller', ['--ros-args', '-p', f'gains:={LQR_K}'])
    node, spinner = ros_node
    road_pub = node.create_publisher(topics.JOINT_STATE_TYPE, topics.ROAD_PROFILE,
                                     STREAM_PUBLISHER_QOS)
    served = {'episode': None, 'next': 0, 'bad': 0}
    wrong_names = JointStateLayout(['wheel'], position=True, velocity=True, effort=False)

    def serve(msg):
        request = parse_road_request(msg.data)
        if request.episode_id != served['episode']:
            served.update(episode=request.episode_id, next=0)
        good = topics.road_layout(request.episode_id)
        other = topics.road_layout('0123456789ab')
        for k in range(served['next'], request.until_step + 1):
            stamp = k * request.dt_ns
            bad = [good.encode(stamp, (float('nan'),), (0.0,)),
                   wrong_names.encode(stamp, (0.0,), (0.0,)),
                   other.encode(stamp, (0.5,), (0.0,)),
                   good.encode(stamp + 5 * request.dt_ns, (0.7,), (0.0,)),
                   b'\x00\x01\x00\x00\xff\xff\xff\x7fgarbage']
            if k > 0:
                bad.append(good.encode(stamp - request.dt_ns, (0.9,), (0.0,)))  # again
            for data in bad:
                road_pub.publish(data)
            served['bad'] += len(bad)
            road_pub.publish(good.encode(stamp, (road_height(stamp),), (0.0,)))
        served['next'] = max(served['next'], request.until_step + 1)

    node.create_subscription(String, topics.ROAD_REQUEST, serve, EPISODE_QOS)
    client = SilClient(node, spinner)
    client.wait_until_connected(20.0, nodes=('plant', 'controller'))  # the test is the road
    assert spinner.spin_until(lambda: road_pub.get_subscription_count() >= 1, 20.0)
    result = client.run_episode('road_fuzz', timeout_sec=60.0)
    assert served['bad'] > 2500
    assert np.isfinite(result.positions).all() and np.isfinite(result.velocities).all()
    assert_matches_exact_integration(result, np.array(LQR_K), 'absolute')
    warnings = [line for line in plant.log().splitlines() if 'dropped' in line]
    assert 0 < len(warnings) < 30  # throttled to about one a second, not one per bad sample


def test_garbage_requests_and_start_stop_storms_end_with_named_outcomes(start_set, ros_node):
    start_set(road=POTHOLE, controller={'gains': LQR_K},
              plant={'autostart': False, 'duration': 0.5})
    node, spinner = ros_node
    rng = np.random.default_rng(RNG_SEED)
    published, reports = [], []
    node.create_subscription(topics.JOINT_STATE_TYPE, topics.STATE,
                             lambda data: published.append(decode_joint_state(data)),
                             STREAM_QOS, callback_group=spinner.hot_group, raw=True)
    status_sub = node.create_subscription(String, topics.EPISODE_STATUS,
                                          lambda m: reports.append(m.data), EPISODE_QOS)
    pubs = {name: node.create_publisher(String, name, EPISODE_QOS)
            for name in (topics.ROAD_REQUEST, topics.EPISODE_STATUS, topics.START_EPISODE,
                         topics.STOP_EPISODE)}
    client = SilClient(node, spinner)
    client.wait_until_connected(20.0)
    assert spinner.spin_until(lambda: all(p.get_subscription_count() >= 1
                                          for p in pubs.values())
                              and status_sub.get_publisher_count() >= 2, 20.0)
    garbage = ['', '{', 'null', '[]', '{"episode_id": 5}', json.dumps(
        {'episode_id': 'x', 'dt_ns': -1, 'until_step': 3}), json.dumps(
        {'episode_id': 'x', 'dt_ns': 1000000, 'until_step': 10 ** 12}),
        '{"event": "finished", "episode": "a", "outcome": "exploded"}', '\x00' * 300,
        'ü' * 5000]
    for text in garbage:  # at the road (requests) and at every client (statuses)
        pubs[topics.ROAD_REQUEST].publish(String(data=text))
        pubs[topics.EPISODE_STATUS].publish(String(data=text))
    names = []
    for _ in range(40):  # a storm of starts and stops, some while an episode runs
        name = ''.join(rng.choice(list('abcxyz_0123456789 éü'), rng.integers(0, 40)))
        if rng.random() < 0.6:
            pubs[topics.START_EPISODE].publish(String(data=name))
            names.append(name.strip())
        else:
            pubs[topics.STOP_EPISODE].publish(String(data=name if rng.random() < 0.5 else ''))
        spinner.spin_some(float(rng.uniform(0.0, 0.05)))
    result = client.run_episode('after_the_storm', timeout_sec=60.0)  # preempts any running
    assert_matches_exact_integration(result, np.array(LQR_K), 'absolute')

    def storm_ends():
        ends = []
        for text in reports:
            try:
                status = parse_status(text)
            except ValueError:
                continue  # the garbage this test sent
            if isinstance(status, EpisodeFinished) and status.episode != 'after_the_storm':
                ends.append(status)
        return ends
    # every start of the storm ended exactly once, in order, with a named outcome
    assert spinner.spin_until(lambda: len(storm_ends()) >= len(names), 10.0)
    ends = storm_ends()
    assert len(ends) == len(names) > 10
    for name, end in zip(names, ends):
        assert end.episode == name if name else re.fullmatch(r'episode_\d+', end.episode)
        assert end.outcome in (Outcome.PREEMPTED, Outcome.STOPPED, Outcome.DONE), end
    assert any(end.outcome is Outcome.PREEMPTED for end in ends)
    assert published and all(np.isfinite(m.position).all() and np.isfinite(m.velocity).all()
                             for m in published)
