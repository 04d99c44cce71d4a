"""The plant's own bag (``record_bag``) against ``ros2 run qc_bag record`` of the same topics in
the same run: the same topics, types, QoS, counts and bytes; readable by ``rosbags`` and
``mcap_ros2``; a plant killed with SIGKILL leaves a file readable up to its last chunk; bad
values are refused and the plant keeps running.
"""

import json
import os
import signal
import subprocess
import time

from mcap.reader import NonSeekingReader, make_reader
import numpy as np
from support.bags import load_metadata, read_bag, wait_recorder_subscribed, wait_until_recorded
from support.episodes import DT, LQR_K, POTHOLE

from qc_client.sil_client import SilClient, SilError

# the main job's topics, as its external recorder takes them
TOPICS = ('/road_profile', '/state', '/actuator_force', '/episode_status', '/episode_settings',
          '/actuator_applied', '/sensors', '/state_estimate', '/road_lookahead')
TOPICS_RELATIVE = [t.lstrip('/') for t in TOPICS]
LQG = {'state_convention': 'deflection', 'lqr_q_diag': [1000.0] * 4, 'lqr_r': 1e-4,
       'state_source': 'estimator'}


def raw_messages(bag):
    """{topic: [serialized bytes]} in the file's order, read with the mcap library."""
    out = {}
    for path in sorted(bag.glob('*.mcap')):
        with open(path, 'rb') as f:
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
                out.setdefault(channel.topic, []).append(message.data)
    return out


def test_plant_bag_holds_what_the_external_recorder_holds(start_set, start_node, ros_node,
                                                           tmp_path):
    from mcap_ros2.reader import read_ros2_messages

    plant_bag, external_bag = tmp_path / 'plant_bag', tmp_path / 'external_bag'
    # with a look-ahead, so that road_lookahead is recorded too
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.6, 'dt': DT,
                                   'lookahead_time': 5 * DT, 'record_bag': str(plant_bag)},
              controller={'gains': LQR_K})
    recorder = start_node('qc_bag', 'record', [*TOPICS, '-o', str(external_bag)])
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    settings = client.node_settings()  # the settings publisher exists from here on
    wait_recorder_subscribed(spinner, node, TOPICS, recorder)
    # an exact-state episode, then one on the estimator (sensors, state_estimate)
    client.announce_settings('exact', settings)
    assert client.run_episode('exact').status.outcome.value == 'done'
    client.set_parameters('controller', LQG)
    client.announce_settings('estimated', client.node_settings())
    status = client.run_episode('estimated').status
    assert status.outcome.value == 'done'
    wait_until_recorded(spinner, external_bag, '/state_estimate', status.states)
    client.set_parameters('plant', {'record_bag': ''})  # closes the bag
    plant_meta = load_metadata(plant_bag)
    # each topic's reader in the recorder takes its messages on its own: stop it only once it
    # has written as many of each as the plant's bag holds
    for entry in plant_meta['topics_with_message_count']:
        wait_until_recorded(spinner, external_bag, entry['topic_metadata']['name'],
                            entry['message_count'])
    assert recorder.stop() == 0, recorder.log()

    external_meta = load_metadata(external_bag)
    assert plant_meta['version'] == 9 and plant_meta['storage_identifier'] == 'mcap'

    def topics(meta):
        return {t['topic_metadata']['name']: (t['topic_metadata'], t['message_count'])
                for t in meta['topics_with_message_count']}
    ours, theirs = topics(plant_meta), topics(external_meta)
    assert set(ours) == set(theirs) == set(TOPICS)
    for name in TOPICS:
        (our_topic, our_count), (their_topic, their_count) = ours[name], theirs[name]
        assert our_count == their_count > 0, name
        for key in ('type', 'serialization_format', 'offered_qos_profiles',
                    'type_description_hash'):
            assert our_topic[key] == their_topic[key], (name, key)
    assert plant_meta['message_count'] == external_meta['message_count']

    ours, theirs = raw_messages(plant_bag), raw_messages(external_bag)
    for name in TOPICS:
        assert ours[name] == theirs[name], f'{name}: the bytes differ'

    # read with readers that share no code with the writer
    decoded = read_bag(plant_bag)
    states = decoded['/state']
    assert len(states) == len(theirs['/state']) > 2 * round(0.6 / DT)
    assert list(states[0].name) == ['sprung_mass', 'unsprung_mass', 'road']
    assert [json.loads(m.data)['episode'] for m in decoded['/episode_settings']] == [
        'exact', 'estimated']
    by_mcap_ros2 = {}
    for m in read_ros2_messages(str(plant_bag / 'plant_bag_0.mcap')):
        by_mcap_ros2.setdefault(m.channel.topic, []).append(m.ros_msg)
    np.testing.assert_array_equal([list(m.position) for m in by_mcap_ros2['/state']],
                                  [list(m.position) for m in states])
    assert 'finished' in by_mcap_ros2['/episode_status'][-1].data


def test_killed_plant_leaves_a_readable_bag(start_set, ros_node, tmp_path):
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / 'killed'
    sil_set = start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.0, 'dt': DT,
                                             'real_time_factor': 1.0, 'record_bag': str(bag)},
                        controller={'gains': LQR_K})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    client.start_episode()
    wait_until_recorded(spinner, bag, '/state', 1500)
    plant = next(n for n in sil_set.nodes if n.name.endswith('plant'))
    killed_at = time.time_ns()
    os.killpg(plant.process.pid, signal.SIGKILL)
    plant.process.wait(timeout=10)
    assert not (bag / 'metadata.yaml').exists()

    decoded, last_time = {}, 0
    with open(bag / 'killed_0.mcap', 'rb') as f:
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for _, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
                decoded.setdefault(channel.topic, []).append(msg)
                last_time = max(last_time, message.log_time)
        except Exception as exc:  # noqa: BLE001 - a torn last record ends the readable part
            print(f'stream ended with {type(exc).__name__}: {exc}')
    assert {'/state', '/actuator_force', '/road_profile', '/episode_status'} <= set(decoded)
    assert killed_at - last_time < 1.0e9, (
        f'the file ends {(killed_at - last_time) / 1e9:.2f} s before the kill')
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                       for m in decoded['/state']])
    first = np.flatnonzero(stamps == 0)[-1]  # state 0 may be sent again until answered
    np.testing.assert_array_equal(np.diff(stamps[first:]), round(DT * 1e9))
    assert len(stamps) - first > 1000


def test_bad_record_values_are_refused_and_the_plant_keeps_running(start_set, ros_node,
                                                                   ros_env, tmp_path):
    taken = tmp_path / 'taken'
    taken.mkdir()
    (taken / 'user_file').write_text('mine')
    empty = tmp_path / 'empty'  # a bag is a new directory: an empty one is refused too
    empty.mkdir()
    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.2, 'dt': DT},
              controller={'gains': LQR_K})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    for values, named in (({'record_bag': str(taken)}, [str(taken), 'exists already']),
                          ({'record_bag': str(empty)}, [str(empty), 'exists already']),
                          ({'record_topics': ['state', 'cabin_temperature']},
                           ['cabin_temperature', 'allowed', 'state_estimate'])):
        try:
            client.set_parameters('plant', values)
        except SilError as exc:
            assert all(text in str(exc) for text in named), str(exc)
        else:
            raise AssertionError(f'{values} was accepted')
    assert client.get_parameters('plant', ['record_bag', 'record_topics']) == {
        'record_bag': '', 'record_topics': list(TOPICS_RELATIVE)}
    assert (taken / 'user_file').read_text() == 'mine' and not os.listdir(empty)
    assert client.run_episode('after').status.outcome.value == 'done'
    client.set_parameters('plant', {'dt': 0.002})  # other parameters are unaffected

    # at start-up: exit 2, one line naming the value, nothing written
    for argument, named in ((f'record_bag:={taken}', str(taken)),
                            ("record_topics:=['state', 'cabin_temperature']",
                             'cabin_temperature')):
        out = subprocess.run(['ros2', 'run', 'qc_plant', 'plant', '--ros-args', '-p', argument],
                             env=ros_env, capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, out.stdout + out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and named in lines[0] and 'Traceback' not in out.stderr, lines
    assert sorted(os.listdir(taken)) == ['user_file']


def test_a_bag_set_during_an_episode_opens_when_it_ends(start_set, ros_node, tmp_path):
    bag = tmp_path / 'next'
    sil_set = start_set(road=POTHOLE, plant={'autostart': False, 'duration': 2.0, 'dt': DT,
                                             'real_time_factor': 1.0},
                        controller={'gains': LQR_K})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    plant = next(n for n in sil_set.nodes if n.name.endswith('plant'))
    client.start_episode('running')
    assert spinner.spin_until(lambda: "episode 'running' started" in plant.log(), 20.0)
    # paced, about 2 s of the episode left; the next one short and at full speed
    client.set_parameters('plant', {'record_bag': str(bag), 'duration': 0.3,
                                    'real_time_factor': 0.0})
    assert not bag.exists(), 'opened in the middle of an episode'
    assert client.wait_for_episode('running').status.outcome.value == 'done'
    assert spinner.spin_until(bag.exists, 10.0), plant.log()
    status = client.run_episode('recorded').status
    client.set_parameters('plant', {'record_bag': ''})
    decoded = read_bag(bag)
    reports = [json.loads(m.data) for m in decoded['/episode_status']]
    assert [(r['episode'], r['event']) for r in reports] == [('recorded', 'started'),
                                                             ('recorded', 'finished')]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in decoded['/state']]
    assert stamps[0] == 0 and len(stamps) >= status.states == round(0.3 / DT) + 1

