"""Bad input, one case each, as a user met it: the tuner, the recorder, replay, the main job, the
road, the report and ``ros2 bag info`` given what they cannot use. Each refuses with one line
naming the value, exit code 2 and no traceback, before any work, and leaves what the user made
as it was; a truncated or odd recording is read and reported for what it is."""

import hashlib
import os
import signal
import subprocess

import numpy as np
import pytest
from support.refusals import assert_one_line_refusal

from qc_bag.bag_writer import BagWriter
from qc_common import topics
from qc_common.cdr import JointStateLayout

TIMEOUT = 60


def run(env, *command, timeout=TIMEOUT):
    return subprocess.run(list(command), env=env, capture_output=True, text=True,
                          timeout=timeout)


def digest(path):
    with open(path, 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()


TUNER = ('ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', '-p', 'backend:=offline',
         '-p', 'population:=2', '-p', 'iterations:=1', '-p', 'record_best:=false')


# ---- the tuner ----------------------------------------------------------------------------

def test_tuner_refuses_an_existing_result_unless_told_to_overwrite(ros_env, tmp_path):
    output = tmp_path / 'mine.yaml'
    output.write_text('best_gains: [1, 2, 3, 4]  # made by hand\n')
    before = digest(output)
    line = assert_one_line_refusal(run(ros_env, *TUNER, '-p', f'output:={output}'),
                                   str(output), 'overwrite:=true')
    assert 'exists' in line
    assert digest(output) == before
    assert sorted(os.listdir(tmp_path)) == ['mine.yaml', 'ros_log']
    proc = run(ros_env, *TUNER, '-p', f'output:={output}', '-p', 'overwrite:=true')
    assert proc.returncode == 0, proc.stderr
    assert digest(output) != before


def test_tuner_refuses_the_checkpoint_of_an_earlier_tuning(ros_env, tmp_path):
    output = tmp_path / 'result.yaml'
    checkpoint = tmp_path / 'result.yaml.checkpoint.json'
    checkpoint.write_text('{"an": "earlier tuning"}')
    assert_one_line_refusal(run(ros_env, *TUNER, '-p', f'output:={output}'),
                            str(checkpoint), 'resume:=true', 'overwrite:=true')
    assert checkpoint.read_text() == '{"an": "earlier tuning"}' and not output.exists()


def test_tuner_refuses_a_directory_as_output_before_tuning(ros_env, tmp_path):
    folder = tmp_path / 'results'
    folder.mkdir()
    line = assert_one_line_refusal(run(ros_env, *TUNER, '-p', f'output:={folder}'),
                                   str(folder))
    assert 'directory' in line
    assert os.listdir(folder) == [] and sorted(os.listdir(tmp_path)) == ['results', 'ros_log']


@pytest.mark.parametrize('setting,name', [('population:=0', 'population'),
                                          ('iterations:=0', 'iterations'),
                                          ('dt:=-1.0', 'dt'), ('c1:=abc', 'c1')])
def test_tuner_names_a_bad_parameter_in_one_line(ros_env, tmp_path, setting, name):
    assert_one_line_refusal(run(ros_env, *TUNER, '-p', setting, '-p',
                                f'output:={tmp_path / "r.yaml"}'), name)


@pytest.mark.parametrize('arguments,named', [(['--params-file', 'MISSING.yaml'], 'MISSING.yaml'),
                                             (['-p', 'output:='], "'-p output:='")])
def test_tuner_names_bad_ros_arguments_in_one_line(ros_env, arguments, named):
    assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_tuner', 'tuner', '--ros-args',
                                *arguments), named)


def test_an_interrupted_tuner_with_a_checkpoint_exits_0_and_says_how_to_resume(ros_env,
                                                                            tmp_path):
    output = tmp_path / 'long.yaml'
    process = subprocess.Popen(
        ['ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', '-p', 'backend:=offline',
         '-p', 'population:=20', '-p', 'iterations:=100000', '-p', 'record_best:=false',
         '-p', f'output:={output}'], env=ros_env, stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines = []
    try:
        for line in process.stdout:
            lines.append(line)
            if 'iteration 2/100000' in line:
                break
        os.killpg(process.pid, signal.SIGINT)
        rest, _ = process.communicate(timeout=TIMEOUT)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    text = ''.join(lines) + rest
    assert process.returncode == 0, text[-2000:]
    assert 'Traceback' not in text
    assert f'-p output:={output} -p resume:=true' in text
    assert (tmp_path / 'long.yaml.checkpoint.json').is_file()


def test_a_second_sigint_during_shutdown_is_ignored(ros_env, start_node):
    plant = start_node('qc_plant', 'plant', ['--ros-args', '-p', 'autostart:=false'])
    assert plant.wait_for_output('plant ready', 30.0), plant.log()
    os.killpg(plant.process.pid, signal.SIGINT)
    os.killpg(plant.process.pid, signal.SIGINT)  # as ros2 launch adds its own to the terminal's
    assert plant.process.wait(TIMEOUT) == 0, plant.log()[-2000:]
    assert 'Traceback' not in plant.log() and 'KeyboardInterrupt' not in plant.log()


# ---- record and replay --------------------------------------------------------------------

def test_record_names_a_bad_ros_argument_in_one_line(ros_env):
    assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_bag', 'record', '/state',
                                '--ros-args', '-p', 'x:='), "'-p x:='")


@pytest.fixture
def small_bag(tmp_path):
    bag = tmp_path / 'small'
    write_states(bag, [(k * 1_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) for k in range(20)])
    return bag


def write_states(path, states, names=None, status=()):
    layout = topics.state_layout() if names is None else JointStateLayout(names)
    writer = BagWriter(str(path))
    writer.add_topic('/state', 'sensor_msgs/msg/JointState')
    if status:
        writer.add_topic('/episode_status', 'std_msgs/msg/String')
    for i, (stamp, positions, velocities) in enumerate(states):
        writer.write('/state', layout.encode(stamp, positions, velocities), 10**9 + i * 10**6)
    for i, text in enumerate(status):
        from rclpy.serialization import serialize_message
        from std_msgs.msg import String
        writer.write('/episode_status', serialize_message(String(data=text)),
                     10**9 + i * 10**8)
    writer.close()


@pytest.mark.parametrize('option,value', [('--rate', 'inf'), ('--start-offset', '1e300')])
def test_replay_refuses_values_that_would_overflow(ros_env, small_bag, option, value):
    arguments = [option, value] + (['--clock'] if option == '--rate' else [])
    assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_bag', 'replay', str(small_bag),
                                *arguments), option, value)


def test_replay_has_one_rule_for_the_rate(ros_env, small_bag):
    lines = [assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_bag', 'replay',
                                         str(small_bag), '--rate', value), value)
             for value in ('-1', '0')]
    assert lines[0].replace("'-1'", 'X') == lines[1].replace("'0'", 'X')
    assert '> 0' in lines[0]


# ---- the main job ---------------------------------------------------------------------------

def test_the_main_job_refuses_an_unusable_recordings_folder_at_once(ros_env, tmp_path):
    not_a_folder = tmp_path / 'recordings'
    not_a_folder.write_text('a file where the folder should be')
    line = assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_bringup', 'sil',
                                       '--recordings', str(not_a_folder), timeout=30),
                                   str(not_a_folder))
    assert 'not a folder' in line


def test_a_second_run_with_the_same_name_fails_at_once(tmp_path, monkeypatch):
    from qc_bringup.run_setup import RunSetupError, prepare_run, release_run

    monkeypatch.setenv('ROS_LOG_DIR', str(tmp_path / 'logs'))
    path, _ = prepare_run('sil', str(tmp_path), 'race', str(tmp_path / 'logs1'))
    assert os.path.isdir(path) and os.listdir(path) == []  # taken, before any tuning
    with pytest.raises(RunSetupError, match='race exists already'):
        prepare_run('sil', str(tmp_path), 'race', str(tmp_path / 'logs2'))
    release_run(path)  # just before the recorder makes the bag there
    assert not os.path.exists(path)


# ---- the road -------------------------------------------------------------------------------

def write_road_bag(path, names=('road',), type_name='sensor_msgs/msg/JointState', samples=200):
    writer = BagWriter(str(path))
    writer.add_topic('/road_profile', type_name)
    layout = JointStateLayout(names)
    for k in range(samples):
        writer.write('/road_profile',
                     layout.encode(k * 1_000_000, (0.001 * k,) * len(names), (1.0,) * len(names)),
                     10**9 + k * 10**6)
        if k % 100 == 99:
            writer.flush()  # as the recorder does every flush period: readable after a kill
    writer.close()
    return next(os.path.join(path, n) for n in os.listdir(path) if n.endswith('.mcap'))


def test_a_truncated_road_bag_reads_as_the_other_readers_read_it(tmp_path):
    from mcap.reader import NonSeekingReader

    from qc_road.recorded_road import load_road

    mcap = write_road_bag(tmp_path / 'road', samples=2000)
    cut = tmp_path / 'cut.mcap'
    with open(mcap, 'rb') as f:
        data = f.read()
    cut.write_bytes(data[:len(data) // 2])
    time, height = load_road(str(cut), 20.0)
    independent = []
    with open(cut, 'rb') as f:
        try:
            for _, _, message in NonSeekingReader(f, validate_crcs=False).iter_messages(
                    log_time_order=False):
                independent.append(message.log_time)
        except Exception:  # noqa: BLE001 - the torn end
            pass
    assert 100 < time.size == len(independent) < 2000
    assert np.allclose(height, 0.001 * np.arange(time.size))


def test_the_road_refuses_foreign_files_naming_what_is_wrong(ros_env, tmp_path):
    foreign = tmp_path / 'foreign.mcap'
    foreign.write_bytes(b'not an mcap file at all' * 10)
    wrong_names = write_road_bag(tmp_path / 'names', names=('wheel',))
    cases = [(str(foreign), 'not an MCAP file'), (wrong_names, "['wheel']")]
    for path, named in cases:
        assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_road', 'road', '--ros-args',
                                    '-p', 'profile:=file', '-p', f'file:={path}'),
                                path, named)


def test_a_road_topic_of_another_type_is_refused(tmp_path):
    from qc_road.recorded_road import load_road

    bag = tmp_path / 'strings'
    writer = BagWriter(str(bag))
    writer.add_topic('/road_profile', 'std_msgs/msg/String')
    writer.write('/road_profile', b'\x00\x01\x00\x00\x02\x00\x00\x00a\x00', 10**9)
    writer.close()
    with pytest.raises(ValueError, match='std_msgs/msg/String'):
        load_road(str(bag), 20.0)


# ---- the report -----------------------------------------------------------------------------

def test_the_report_refuses_states_with_other_names(ros_env, tmp_path):
    bag = tmp_path / 'renamed'
    write_states(bag, [(k * 10**6, (0.0,) * 3, (0.0,) * 3) for k in range(10)],
                 names=('body', 'wheel', 'ground'))
    assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_analysis', 'report', str(bag),
                                '-o', str(tmp_path / 'out')), "['body', 'wheel', 'ground']")
    assert not (tmp_path / 'out').exists()


def status_lines(name, finished=True, steps=99):
    from qc_common.episode import EpisodeFinished, EpisodeStarted, Outcome

    lines = [EpisodeStarted(name, 0.001, 0.1, 'abc').to_json()]
    if finished:
        lines.append(EpisodeFinished(name, Outcome.DONE, steps, steps + 1, 0.099, 0.1,
                                     '').to_json())
    return lines


def test_the_report_says_a_bag_is_truncated_and_how_many_episodes_are_complete(ros_env,
                                                                                tmp_path):
    bag = tmp_path / 'killed'
    moving = [(k * 10**6, (np.sin(k / 10), 0.0, 0.0), (0.0,) * 3) for k in range(100)]
    write_states(bag, moving + moving[:60], status=status_lines('first') +
                 status_lines('second', finished=False))
    mcap = next(p for p in bag.iterdir() if p.suffix == '.mcap')
    data = mcap.read_bytes()
    cut = tmp_path / 'killed.mcap'
    cut.write_bytes(data[:len(data) - 2500])
    proc = run(ros_env, 'ros2', 'run', 'qc_analysis', 'report', str(cut), '-o',
               str(tmp_path / 'out'), '--no-plots')
    assert proc.returncode == 0, proc.stderr
    assert 'truncated' in proc.stderr and 'episodes are complete' in proc.stderr, proc.stderr
    report = (tmp_path / 'out' / 'report.md').read_text()
    assert 'truncated' in report


def test_the_report_warns_on_non_finite_states(ros_env, tmp_path):
    bag = tmp_path / 'nan'
    states = [(k * 10**6, (0.01 * k, 0.0, 0.0), (0.0,) * 3) for k in range(50)]
    states[20] = (20 * 10**6, (float('nan'), 0.0, 0.0), (0.0,) * 3)
    write_states(bag, states)
    proc = run(ros_env, 'ros2', 'run', 'qc_analysis', 'report', str(bag), '-o',
               str(tmp_path / 'out'), '--no-plots')
    assert 'Traceback' not in proc.stderr
    assert '1 of its 50 states hold non-finite values' in proc.stderr, proc.stderr


def test_the_report_refuses_to_write_into_a_folder_a_user_filled(ros_env, small_bag, tmp_path):
    folder = tmp_path / 'notes'
    folder.mkdir()
    (folder / 'mine.txt').write_text('keep me')
    assert_one_line_refusal(run(ros_env, 'ros2', 'run', 'qc_analysis', 'report',
                                str(small_bag), '-o', str(folder)), str(folder), '--overwrite')
    assert os.listdir(folder) == ['mine.txt']


# ---- ros2 bag info --------------------------------------------------------------------------

def test_bag_info_counts_and_lists_services_as_rosbag2_jazzy_does(ros_env, tmp_path):
    from mcap.writer import Writer

    path = tmp_path / 'services.mcap'
    with open(path, 'wb') as f:
        writer = Writer(f)
        writer.start(profile='ros2', library='test')
        state = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        event = writer.register_schema('rcl_interfaces/srv/GetParameters_Event', 'ros2msg', b'')
        channels = {'/state': writer.register_channel('/state', 'cdr', state),
                    '/plant/get_parameters/_service_event': writer.register_channel(
                        '/plant/get_parameters/_service_event', 'cdr', event)}
        for k in range(5):
            writer.add_message(channels['/state'], 10**9 + k, b'\x00\x01\x00\x00', 10**9 + k)
        for k in range(3):
            writer.add_message(channels['/plant/get_parameters/_service_event'], 10**9 + 10 + k,
                               b'\x00\x01\x00\x00', 10**9 + 10 + k)
        writer.finish()
    proc = run(ros_env, 'ros2', 'bag', 'info', str(path))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert 'Messages:          5' in lines
    assert ('Topic information: Topic: /state | Type: sensor_msgs/msg/JointState | Count: 5 | '
            'Serialization Format: cdr') in lines
    assert '_service_event' not in '\n'.join(line for line in lines if 'Topic:' in line)
    assert 'Service:           1' in lines
    assert ('Service information: Service: /plant/get_parameters | Type: '
            'rcl_interfaces/srv/GetParameters | Event Count: 3 | Serialization Format: cdr'
            ) in lines
    names = run(ros_env, 'ros2', 'bag', 'info', '-t', str(path)).stdout.split()
    assert names == ['/state']
