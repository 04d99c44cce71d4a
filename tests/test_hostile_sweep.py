"""What a hostile sweep found, one test per defect, each run as a user would: the executables
given a value they cannot use refuse it in one line with exit code 2, no traceback, and leave
what the user made as it was."""

import os
import subprocess

import pytest
from support.refusals import assert_one_line_refusal
from support.ros2cli import ROS2, needs_stand_in

TIMEOUT = 60

EXECUTABLES = [('qc_road', 'road'), ('qc_plant', 'plant'), ('qc_controller', 'controller'),
               ('qc_tuner', 'tuner'), ('qc_bringup', 'sil'), ('qc_bringup', 'study'),
               ('qc_bag', 'record', '-o', 'never_written', '/state'), ('qc_live', 'live')]


def run(env, *command, timeout=TIMEOUT, cwd=None):
    return subprocess.run(list(command), env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


# 5. ``ROS_DOMAIN_ID=²`` crashed every executable: ``isdigit()`` accepts '²', ``int()`` does not.
@pytest.mark.parametrize('domain', ['²', '٣', '1²'])
@pytest.mark.parametrize('executable', EXECUTABLES, ids=lambda e: e[1])
def test_a_domain_id_of_non_ascii_digits_is_refused(ros_env, tmp_path, executable, domain):
    env = dict(ros_env, ROS_DOMAIN_ID=domain)
    proc = run(env, 'ros2', 'run', *executable, cwd=tmp_path)
    assert_one_line_refusal(proc, 'ROS_DOMAIN_ID', repr(domain))
    assert not (tmp_path / 'never_written').exists()


@needs_stand_in
@pytest.mark.parametrize('command', [('topic', 'list'), ('node', 'list'), ('param', 'list'),
                                     ('topic', 'pub', '--once', '/x', 'std_msgs/msg/String',
                                      '{}')])
def test_the_ros2_command_refuses_a_domain_id_it_cannot_read(ros_env, command):
    proc = run(dict(ros_env, ROS_DOMAIN_ID='²'), str(ROS2), *command)
    assert_one_line_refusal(proc, 'ROS_DOMAIN_ID', "'²'")


# 1. ``study --output DIR/name.md`` deleted an existing folder ``DIR/name/`` and all in it, and
# ``--output notes.txt`` replaced an existing file.
def test_the_study_leaves_a_folder_beside_its_output_that_it_did_not_make(ros_env, tmp_path):
    photos = tmp_path / 'name'
    photos.mkdir()
    (photos / 'holiday.png').write_bytes(b'mine')
    proc = run(ros_env, 'ros2', 'run', 'qc_bringup', 'study', '--reduced', '--output',
               str(tmp_path / 'name.md'), '--recordings', str(tmp_path / 'rec'))
    assert_one_line_refusal(proc, str(photos), '--overwrite')
    assert (photos / 'holiday.png').read_bytes() == b'mine'
    assert not (tmp_path / 'name.md').exists() and not (tmp_path / 'rec').exists()


def test_the_study_does_not_replace_a_file_it_did_not_write(ros_env, tmp_path):
    notes = tmp_path / 'notes.txt'
    notes.write_text('my notes\n')
    proc = run(ros_env, 'ros2', 'run', 'qc_bringup', 'study', '--reduced', '--output',
               str(notes), '--recordings', str(tmp_path / 'rec'))
    assert_one_line_refusal(proc, str(notes), 'exists already', '--overwrite')
    assert notes.read_text() == 'my notes\n'


def test_the_study_replaces_only_what_an_earlier_study_wrote(tmp_path):
    from qc_analysis.study_files import FIGURES_MARK, GENERATED_BY, check_study_outputs
    from qc_common.startup import BadInput

    document, figures = tmp_path / 'study.md', tmp_path / 'study'
    document.write_text(f'# The paper\n\n{GENERATED_BY} --reduced`; do not edit.\n')
    figures.mkdir()
    (figures / 'fig11.png').write_bytes(b'')
    with pytest.raises(BadInput, match='did not make'):
        check_study_outputs(str(document))
    (figures / FIGURES_MARK).write_bytes(b'')
    check_study_outputs(str(document))  # both the study's own: replaced
    document.write_text('# My own study\n')
    with pytest.raises(BadInput, match='exists already'):
        check_study_outputs(str(document))
    check_study_outputs(str(document), overwrite=True)
    (tmp_path / 'plain').write_text('a file where the figures would go')
    with pytest.raises(BadInput, match='not a folder'):
        check_study_outputs(str(tmp_path / 'plain.md'), overwrite=True)


# 7. ``sil --namespace 'bad ns'`` gave an InvalidTopicNameException traceback; ``sil --log-dir``
# naming an existing file a FileExistsError, leaving an empty run folder.
@pytest.mark.parametrize('namespace, reason', [('bad ns', 'alphanumerics'),
                                               ('/a//b', "repeated '/'"),
                                               ('/9lives', 'starts with a number')])
def test_the_main_job_refuses_a_namespace_ros_would_refuse(ros_env, tmp_path, namespace, reason):
    proc = run(ros_env, 'ros2', 'run', 'qc_bringup', 'sil', '--namespace', namespace,
               '--recordings', str(tmp_path / 'rec'))
    assert_one_line_refusal(proc, repr(namespace), reason)
    assert not (tmp_path / 'rec').exists()


def test_the_main_job_refuses_a_file_as_its_log_folder_before_making_anything(ros_env, tmp_path):
    (tmp_path / 'a_file').write_text('mine')
    proc = run(ros_env, 'ros2', 'run', 'qc_bringup', 'sil', '--log-dir', str(tmp_path / 'a_file'),
               '--recordings', str(tmp_path / 'rec'))
    assert_one_line_refusal(proc, '--log-dir', str(tmp_path / 'a_file'))
    assert (tmp_path / 'a_file').read_text() == 'mine'
    assert not (tmp_path / 'rec').exists()


# 10. Weights at the ends of the doubles' range printed scipy's two-line RuntimeWarning before
# the error line; weights with lqr_r 0 ran silently with K = 0.
@pytest.mark.parametrize('q, r, named', [
    ('[1e308, 1e308, 1e308, 1e308]', '1e-300', 'no stabilising LQR'),
    ('[1.0, 1.0, 1.0, 1.0]', '0.0', 'lqr_r'),
    ('[1.0, 1.0, 1.0, 1.0]', None, 'lqr_r')])
def test_the_controller_refuses_weights_it_cannot_design_with(ros_env, q, r, named):
    args = ['-p', f'lqr_q_diag:={q}'] + (['-p', f'lqr_r:={r}'] if r is not None else [])
    proc = run(ros_env, 'ros2', 'run', 'qc_controller', 'controller', '--ros-args', *args)
    line = assert_one_line_refusal(proc, 'lqr_q_diag', named)
    assert 'Warning' not in proc.stderr, line


def write_bag(path, states=20):
    """A bag of ``states`` states of random values (so that compression keeps their size)."""
    import random

    from qc_bag.bag_writer import BagWriter
    from qc_common import topics

    layout = topics.state_layout()
    writer = BagWriter(str(path), chunk_size=16 * 1024)  # chunks a cut leaves whole
    writer.add_topic('/state', 'sensor_msgs/msg/JointState')
    values = random.Random(0)
    for k in range(states):
        positions = tuple(values.uniform(-0.1, 0.1) for _ in range(3))
        writer.write('/state', layout.encode(k * 1_000_000, positions, (0.0,) * 3),
                     10**9 + k * 10**6)
    writer.close()
    return path


# 9. A FIFO as ``--params-file``, or as the ``.mcap`` given to replay, report or ``ros2 bag
# info``, hung with no output.
@pytest.mark.parametrize('executable', [e for e in EXECUTABLES if e[1] not in ('sil', 'study')],
                         ids=lambda e: e[1])
def test_a_fifo_as_params_file_is_refused(ros_env, tmp_path, executable):
    fifo = tmp_path / 'params.yaml'
    os.mkfifo(fifo)
    proc = run(ros_env, 'ros2', 'run', *executable, '--ros-args', '--params-file', str(fifo),
               cwd=tmp_path)
    assert_one_line_refusal(proc, '--params-file', str(fifo), 'not a regular file')


@pytest.mark.parametrize('command', [('ros2', 'run', 'qc_analysis', 'report'),
                                     ('ros2', 'run', 'qc_bag', 'replay')], ids=['report', 'replay'])
@pytest.mark.parametrize('where', ['bare', 'in_a_folder'])
def test_a_fifo_as_a_bag_file_is_refused(ros_env, tmp_path, command, where):
    if where == 'bare':
        fifo = bag = tmp_path / 'run.mcap'
    else:
        bag = tmp_path / 'run'
        bag.mkdir()
        fifo = bag / 'run_0.mcap'
    os.mkfifo(fifo)
    proc = run(ros_env, *command, str(bag))
    assert_one_line_refusal(proc, str(bag), 'not a regular file')


@needs_stand_in
def test_bag_info_refuses_a_fifo_in_a_bag_folder(ros_env, tmp_path):
    bag = write_bag(tmp_path / 'run')
    [mcap] = bag.glob('*.mcap')
    mcap.unlink()
    os.mkfifo(mcap)
    proc = run(ros_env, str(ROS2), 'bag', 'info', str(bag))
    assert proc.returncode == 1 and 'not a regular file' in proc.stderr, proc.stderr
    assert 'Traceback' not in proc.stderr


# 13. A random-bytes ``metadata.yaml`` gave "'utf-8' codec can't decode byte 0x84 in position 2",
# naming no file; random bytes inside an MCAP "(KeyError: 241)".
def test_a_metadata_file_that_is_not_text_is_named(ros_env, tmp_path):
    bag = write_bag(tmp_path / 'run')
    (bag / 'metadata.yaml').write_bytes(bytes([0x84, 0xff, 0x00, 0x93]) * 64)
    for command in (('ros2', 'run', 'qc_analysis', 'report'), ('ros2', 'run', 'qc_bag', 'replay')):
        line = assert_one_line_refusal(run(ros_env, *command, str(bag)), str(bag), 'metadata.yaml',
                                'not text')
        assert 'codec' not in line


def test_a_record_naming_an_unknown_channel_is_called_corrupt(ros_env, tmp_path):
    import struct

    from mcap.writer import Writer

    from qc_common import topics

    path = tmp_path / 'run.mcap'
    with open(path, 'wb') as f:  # unchunked, so that a record's channel id can be edited
        writer = Writer(f, use_chunking=False)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        channel = writer.register_channel('/state', 'cdr', schema)
        for k in range(5):
            writer.add_message(channel, 10**9 + k, topics.state_layout().encode(
                k * 10**6, (0.0,) * 3, (0.0,) * 3), 10**9 + k, sequence=k)
        writer.finish()
    data = bytearray(path.read_bytes())
    position = 8  # after the magic: opcode (1 byte), length (8), then the record
    while data[position] != 0x05:  # the first message record
        position += 9 + struct.unpack_from('<Q', data, position + 1)[0]
    struct.pack_into('<H', data, position + 9, 241)
    path.write_bytes(bytes(data))
    line = assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_analysis', 'report', str(path)),
                            str(path), 'corrupt data', '241')
    assert 'KeyError' not in line


# 4. Resuming from an edited checkpoint gave AttributeError, KeyError and broadcast or reshape
# ValueError tracebacks, or ran on from iteration -5 or with a wrong-length pbest_costs.
TUNER = ('ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', '-p', 'backend:=offline',
         '-p', 'population:=4', '-p', 'iterations:=2', '-p', 'output:=tuned.yaml')


def _drop(name):
    return lambda saved: saved.pop(name)


def _set_swarm(name, value):
    return lambda saved: saved['samplers'][0].__setitem__(name, value)


EDITS = {
    'settings_missing': _drop('settings'),
    'episodes_missing': _drop('episodes'),
    'episodes_not_a_list': lambda saved: saved.__setitem__('episodes', 'nope'),
    'an_episode_without_gains': lambda saved: saved['episodes'][0].pop('gains'),
    'elapsed_negative': lambda saved: saved.__setitem__('elapsed', -1.0),
    'a_list_not_an_object': lambda saved: saved.clear() or saved.__setitem__('_list', True),
    'iteration_negative': _set_swarm('iteration', -5),
    'pbest_costs_too_short': lambda saved: saved['samplers'][0]['pbest_costs'].pop(),
    'positions_ragged': lambda saved: saved['samplers'][0]['positions'][0].pop(),
    'velocities_not_numbers': _set_swarm('velocities', 'fast'),
    'rng_not_a_state': _set_swarm('rng', 5),
    'a_cost_nan': lambda saved: saved['samplers'][0]['pbest_costs'].__setitem__(0, float('nan')),
    'swarm_settings_edited':
        lambda saved: saved['samplers'][0]['settings'].__setitem__('c1', 9.0),
}


@pytest.fixture(scope='module')
def finished_tuning(tmp_path_factory):
    from support.environment import isolated_env

    folder = tmp_path_factory.mktemp('tuning')
    env = isolated_env(folder / 'ros_log')
    proc = run(env, *TUNER, cwd=folder, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return folder / 'tuned.yaml.checkpoint.json'


@pytest.mark.parametrize('edit', sorted(EDITS))
def test_an_edited_checkpoint_is_refused_before_any_work(ros_env, tmp_path, finished_tuning,
                                                          edit):
    import json

    saved = json.loads(finished_tuning.read_text())
    EDITS[edit](saved)
    if '_list' in saved:
        saved = [1, 2, 3]
    checkpoint = tmp_path / 'tuned.yaml.checkpoint.json'
    checkpoint.write_text(json.dumps(saved))
    proc = run(ros_env, *TUNER, '-p', 'resume:=true', cwd=tmp_path)
    assert_one_line_refusal(proc, 'checkpoint', str(checkpoint.name))
    assert not (tmp_path / 'tuned.yaml').exists()


def test_the_unedited_checkpoint_still_resumes(ros_env, tmp_path, finished_tuning):
    (tmp_path / finished_tuning.name).write_bytes(finished_tuning.read_bytes())
    proc = run(ros_env, *TUNER, '-p', 'resume:=true', cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'resuming' in proc.stderr + proc.stdout


# --- over DDS: a running set of ros2 run processes ---------------------------------------------
def _plant_log(sil_set):
    return next(n for n in sil_set.nodes if n.name == 'plant').log()


# 2. ``ros2 param set /plant record_bag <a 252-character name>`` timed out and killed the plant
# (``File name too long`` when ``<name>_0.mcap`` was made); a 5000-character one was accepted and
# recorded nothing.
def test_a_record_bag_the_file_system_cannot_hold_is_refused_and_the_plant_runs_on(
        start_set, ros_node, tmp_path):
    from support.episodes import LQR_K, POTHOLE

    from qc_client.sil_client import SilClient, SilError

    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.2},
              controller={'gains': LQR_K})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    for path, named in ((tmp_path / ('b' * 250), 'bytes long'),
                        (tmp_path / '/'.join(['d'] * 2500), 'bytes long')):
        with pytest.raises(SilError, match=named):
            client.set_parameters('plant', {'record_bag': str(path)})
    assert client.get_parameters('plant', ['record_bag']) == {'record_bag': ''}
    assert client.run_episode('after').status.outcome.value == 'done'
    assert not [n for n in os.listdir(tmp_path) if n.startswith(('bbb', 'd'))], 'nothing made'


# 14. A 1 MB episode name was accepted and logged in full twice per episode.
def test_an_overlong_episode_name_is_dropped_and_the_running_episode_goes_on(
        start_set, ros_node):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from support.episodes import LQR_K, POTHOLE

    from qc_client.sil_client import SilClient, SilError
    from qc_common import topics
    from qc_common.episode import Outcome

    sil_set = start_set(road=POTHOLE, controller={'gains': LQR_K},
                        plant={'autostart': False, 'duration': 2.0, 'real_time_factor': 1.0})
    node, spinner = ros_node
    client = SilClient(node, spinner)
    client.wait_until_connected(timeout_sec=20.0)
    with pytest.raises(SilError, match='at most 200'):
        client.start_episode('n' * 201)  # the client refuses it too
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    raw_start = node.create_publisher(String, topics.START_EPISODE, qos)
    assert spinner.spin_until(lambda: raw_start.get_subscription_count() >= 1, 20.0)
    name = client.start_episode('running')
    assert spinner.spin_until(lambda: client.states_received() > 100, 20.0)
    raw_start.publish(String(data='x' * 1_000_000))
    assert spinner.spin_until(lambda: client.episode_finished(name) is not None, 30.0)
    assert client.episode_finished(name).outcome is Outcome.DONE, 'not preempted'
    log = _plant_log(sil_set)
    assert 'at most 200' in log and 'x' * 100 not in log, log[-2000:]


# 17. Every start that preempted an episode logged "dropped actuator force stamped ...
# expected 0 ns": the controller's answer to the preempted episode's last state, arriving late.
def test_a_start_that_preempts_an_episode_logs_no_dropped_force(start_set, ros_node):
    from support.episodes import LQR_K, POTHOLE

    from qc_client.sil_client import SilClient
    from qc_common.episode import Outcome

    sil_set = start_set(road=POTHOLE, controller={'gains': LQR_K},
                        plant={'autostart': False, 'duration': 30.0})
    node, spinner = ros_node
    client = SilClient(node, spinner)
    client.wait_until_connected(timeout_sec=20.0)
    for round_ in range(3):
        client.start_episode(f'first_{round_}')
        assert spinner.spin_until(lambda: client.states_received() > 500, 20.0)
        second = client.start_episode(f'second_{round_}')  # preempts the first at full speed
        assert spinner.spin_until(lambda: client.states_received() > 100, 20.0)
        client.stop_episode(second)
        assert spinner.spin_until(lambda name=second: client.episode_finished(name) is not None,
                                  20.0)
    assert client.episode_finished(second).outcome is Outcome.STOPPED
    log = _plant_log(sil_set)
    assert all(f'first_{i}' in log for i in range(3)), log[-2000:]
    assert log.count('preempted') >= 3, log[-2000:]
    assert 'dropped actuator force' not in log, log[-3000:]


# 3. The road with ``profile file``: a CSV with a 200 000-character field killed a running road
# (``_csv.Error``), ``file:=/dev/zero`` grew to 5 GB, a FIFO blocked the node for good.
def _road_files(tmp_path):
    huge_field = tmp_path / 'huge_field.csv'
    huge_field.write_text('time,height\n0,' + 'x' * 200_000 + '\n1,0\n')
    fifo = tmp_path / 'road.csv'
    os.mkfifo(fifo)
    return {'huge_field': (huge_field, 'field larger than field limit'),
            'dev_zero': ('/dev/zero', 'not a regular file'),
            'fifo': (fifo, 'not a regular file')}


@pytest.mark.parametrize('case', ['huge_field', 'dev_zero', 'fifo'])
def test_the_road_refuses_a_file_it_cannot_read_at_start_up(ros_env, tmp_path, case):
    path, named = _road_files(tmp_path)[case]
    proc = run(ros_env, 'ros2', 'run', 'qc_road', 'road', '--ros-args', '-p', 'profile:=file',
               '-p', f'file:={path}')
    assert_one_line_refusal(proc, str(path), named)


def test_a_running_road_refuses_such_files_and_runs_on(start_set, ros_node, tmp_path):
    from support.episodes import LQR_K, POTHOLE

    from qc_client.sil_client import SilClient, SilError

    start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.2},
              controller={'gains': LQR_K})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=20.0)
    for path, named in _road_files(tmp_path).values():
        with pytest.raises(SilError, match=named):
            client.set_parameters('road', {'profile': 'file', 'file': str(path)})
    assert client.get_parameters('road', ['profile']) == {'profile': 'pothole'}
    assert client.run_episode('after').status.outcome.value == 'done'


# 11. A bag whose ``.mcap`` was cut to half, ``metadata.yaml`` intact: report exited 0 with no
# warning, printing metrics of a quarter of the states as valid; replay said "published 2658
# messages" where the metadata says 10007.
@pytest.fixture
def cut_bag(tmp_path):
    bag = write_bag(tmp_path / 'run', states=4000)
    [mcap] = bag.glob('*.mcap')
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])
    return bag


def test_the_report_says_a_cut_bag_is_truncated(ros_env, cut_bag, tmp_path):
    proc = run(ros_env, 'ros2', 'run', 'qc_analysis', 'report', str(cut_bag),
               '--output', str(tmp_path / 'report'))
    text = proc.stdout + proc.stderr + ''.join(
        p.read_text() for p in (tmp_path / 'report').glob('*.md'))
    assert 'truncated' in text and 'of the 4000 messages metadata.yaml lists' in text, text[-2000:]


def test_replay_says_a_cut_bag_is_truncated(ros_env, cut_bag):
    proc = run(ros_env, 'ros2', 'run', 'qc_bag', 'replay', str(cut_bag))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'truncated' in proc.stderr and 'of the 4000 messages' in proc.stderr, proc.stderr


@needs_stand_in
def test_bag_info_says_a_cut_bag_is_truncated(ros_env, cut_bag):
    proc = run(ros_env, str(ROS2), 'bag', 'info', str(cut_bag))
    assert proc.returncode == 0 and 'truncated' in proc.stderr, proc.stderr


# 8. Ctrl-C in the first seconds of the plant or the controller (importing scipy and control)
# gave a KeyboardInterrupt traceback; at the moment the plant logged "ready", ``no attribute
# '_sigint_gc'``; a publish after SIGINT "bad ROS arguments ... context is invalid", exit 2.
@pytest.mark.parametrize('executable', [('qc_plant', 'plant'), ('qc_controller', 'controller'),
                                        ('qc_tuner', 'tuner', '--ros-args', '-p',
                                         'backend:=offline', '-p', 'record_best:=false')],
                         ids=lambda e: e[1])
def test_ctrl_c_or_sigterm_at_any_moment_of_start_up_stops_quietly(tmp_path, executable):
    import signal

    from support.environment import isolated_env
    from support.fuzz import Case, run_cases

    envs = [isolated_env(tmp_path / 'logs') for _ in range(3)]
    moments = [round(0.3 * k, 2) for k in range(1, 11)]  # 0.3 s to 3 s, past "ready"
    extra = (['-p', f'output:={tmp_path / "tuned.yaml"}', '-p', 'overwrite:=true']
             if executable[1] == 'tuner' else [])
    cases = [Case(executable[1], ['ros2', 'run', *executable, *extra], 30.0, f'{sig!r} {at}',
                  stop=(sig, at))
             for at in moments for sig in (signal.SIGINT, signal.SIGTERM)]
    (tmp_path / 'work').mkdir()
    run_cases(cases, envs, str(tmp_path / 'work'))


# 8. Every SIGTERM, and every launch Ctrl-C, of a recording plant ended in "Failed to publish log
# message to rosout: publisher's context is invalid".
@pytest.mark.parametrize('stop_with', ['SIGTERM', 'SIGINT'])
def test_a_recording_plant_stopped_by_a_signal_closes_its_bag_in_silence(
        start_set, ros_node, tmp_path, stop_with):
    import signal

    from support.episodes import LQR_K, POTHOLE

    from qc_client.sil_client import SilClient

    bag = tmp_path / 'plant_bag'
    sil_set = start_set(road=POTHOLE, controller={'gains': LQR_K},
                        plant={'autostart': False, 'duration': 30.0, 'record_bag': str(bag)})
    node, spinner = ros_node
    client = SilClient(node, spinner)
    client.wait_until_connected(timeout_sec=20.0)
    client.start_episode('stopped')
    assert spinner.spin_until(lambda: client.states_received() > 200, 20.0)
    plant = next(n for n in sil_set.nodes if n.name == 'plant')
    os.killpg(plant.process.pid, getattr(signal, stop_with))
    assert plant.process.wait(timeout=20) == 0
    log = plant.log()
    assert 'recorded' in log and 'messages to' in log, log[-2000:]
    assert 'Failed to publish' not in log and 'Traceback' not in log, log[-2000:]
    from qc_bag.bag_reader import open_bag

    assert open_bag(str(bag)).message_count > 200


# 6. Write failures: the tuner on a full disk (Errno 28 traceback, a ``.checkpoint.json.tmp``
# left) and ``record`` on a full disk (two chained tracebacks).
@pytest.fixture
def full_disk(tmp_path):
    """A 320 KiB file system, nearly full (a tmpfs: needs root, as CI has)."""
    folder = tmp_path / 'small_disk'
    folder.mkdir()
    made = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=320k', 'tmpfs', str(folder)],
                          capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f'cannot mount a small tmpfs here: {made.stderr.strip()}')
    try:
        yield folder
    finally:
        subprocess.run(['umount', '-l', str(folder)], check=False)


def _fill(folder, leave_bytes):
    stats = os.statvfs(folder)
    (folder / 'filler').write_bytes(b'\0' * max(0, stats.f_bavail * stats.f_frsize - leave_bytes))


def test_the_tuner_on_a_full_disk_stops_in_one_line_and_leaves_no_partial_file(ros_env,
                                                                               full_disk):
    _fill(full_disk, 6000)  # room for the first checkpoint, not for the result
    proc = run(ros_env, 'ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', '-p',
               'backend:=offline', '-p', 'record_best:=false', '-p', 'iterations:=3', '-p',
               'population:=4', '-p', f'output:={full_disk / "tuned.yaml"}', timeout=120)
    shown = f'rc {proc.returncode}\n{proc.stderr[-2000:]}'
    assert proc.returncode == 1 and 'Traceback' not in proc.stderr, shown
    errors = [line for line in proc.stderr.splitlines() if line.startswith('tuner:')]
    assert len(errors) == 1 and 'No space left on device' in errors[0], shown
    assert 'resume:=true' in errors[0], shown
    left = sorted(os.listdir(full_disk))
    assert not [name for name in left if name.endswith('.tmp')], left
    assert 'tuned.yaml' not in left, left


def test_record_on_a_full_disk_stops_in_one_line_and_keeps_what_it_wrote(ros_env, ros_node,
                                                                         full_disk):
    import base64
    import signal

    from std_msgs.msg import String

    _fill(full_disk, 100_000)
    node, spinner = ros_node
    publisher = node.create_publisher(String, '/fill', 10)
    recorder = subprocess.Popen(['ros2', 'run', 'qc_bag', 'record', '-o',
                                 str(full_disk / 'bag'), '/fill'], env=ros_env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True)
    try:
        assert spinner.spin_until(lambda: publisher.get_subscription_count() >= 1, 20.0)
        for _ in range(20_000):  # incompressible payloads until the recorder gives up
            if recorder.poll() is not None:
                break
            publisher.publish(String(data=base64.b64encode(os.urandom(1500)).decode()))
            spinner.spin_some(0.001)
        out, err = recorder.communicate(timeout=30)
    finally:
        if recorder.poll() is None:
            os.killpg(recorder.pid, signal.SIGINT)
            recorder.communicate(timeout=30)
    shown = f'rc {recorder.returncode}\n{err[-2000:]}'
    assert recorder.returncode == 1 and 'Traceback' not in err, shown
    errors = [line for line in err.splitlines() if line.startswith('record:')]
    assert len(errors) == 1 and 'No space left on device' in errors[0], shown
    assert os.path.getsize(full_disk / 'bag' / 'bag_0.mcap') > 0


# 6. A 245-character output name: the checkpoint beside it (``<output>.checkpoint.json``) was too
# long for the file system, found only when it was first written (Errno 36, a traceback).
def test_the_tuner_refuses_an_output_whose_checkpoint_name_is_too_long(ros_env, tmp_path):
    output = tmp_path / ('t' * 240 + '.yaml')
    proc = run(ros_env, 'ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', '-p',
               'backend:=offline', '-p', 'record_best:=false', '-p', f'output:={output}')
    assert_one_line_refusal(proc, 'checkpoint', 'bytes long', 'at most 255')
    assert not [name for name in os.listdir(tmp_path) if name.startswith('ttt')], 'nothing made'


# 15. The README's ``ros2 topic pub --once /start_episode ...`` was lost now and then with the
# real ros2cli: it waits until *it* sees the plant, and exits 0.1 s after its message, often
# before the plant has seen it and asked for the message again. The README's own line, as
# written there, with whatever ``ros2`` this machine has.
def test_the_readme_way_to_start_an_episode_by_hand_starts_it(start_set, ros_node, ros_env):
    import shlex

    from support.episodes import LQR_K, POTHOLE

    from qc_client.sil_client import SilClient

    readme = os.path.join(os.path.dirname(__file__), '..', 'README.md')
    with open(readme, encoding='utf-8') as f:
        line = next(text.strip() for text in f
                    if text.strip().startswith('ros2 topic pub') and '/start_episode' in text)
    start_set(road=POTHOLE, controller={'gains': LQR_K},
              plant={'autostart': False, 'duration': 0.5})
    node, spinner = ros_node
    client = SilClient(node, spinner, collect=False)
    client.wait_until_connected(timeout_sec=30.0)
    for trial in range(2):
        name = f'by_hand_{trial}'
        command = [word.replace('run2', name) for word in shlex.split(line)]
        proc = run(ros_env, *command)
        assert proc.returncode == 0, proc.stderr
        assert spinner.spin_until(lambda n=name: client.episode_finished(n) is not None, 30.0), \
            f'{command} started no episode {name!r}'


# A node started by a script as `plant &` (a non-interactive shell starts it with SIGINT
# ignored) ran on after `kill -INT`, where an rclpy node of the stock handlers stops.
def test_a_node_started_with_sigint_ignored_still_stops_on_sigint(ros_env, ros_node, tmp_path):
    import signal
    import subprocess

    log = tmp_path / 'road.log'
    with open(log, 'w') as out:
        # the shell ignores SIGINT itself, so that it stays to tell the node's exit status
        road = subprocess.Popen(['bash', '-c', 'trap "" INT; ros2 run qc_road road & wait $!; '
                                 'echo "road exited $?"'], stdout=out,
                                stderr=subprocess.STDOUT, env=ros_env, start_new_session=True)
    try:
        node, spinner = ros_node
        assert spinner.spin_until(lambda: 'road' in node.get_node_names(), 20.0), log.read_text()
        os.killpg(road.pid, signal.SIGINT)
        assert road.wait(timeout=20) == 0, log.read_text()[-2000:]
        assert 'road exited 0' in log.read_text() and 'Traceback' not in log.read_text()
    finally:
        if road.poll() is None:
            os.killpg(road.pid, signal.SIGKILL)
            road.wait()
