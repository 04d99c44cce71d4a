"""Bad input to every executable (hypothesis, derandomised, EXAMPLES cases each): random bad
``-p`` values of every declared parameter (wrong type, NaN, infinities, huge, empty, out of
range), malformed ROS arguments and parameter files, random bad options and bad files
(missing, empty, foreign, truncated, a directory, a FIFO, a device, a name too long for the
file system), a ``ROS_DOMAIN_ID`` of non-ASCII digits, and Ctrl-C or SIGTERM at a drawn moment
of a good start. Each run must end within its time limit with exit code 2 and an error line
(a signalled one: quietly, ``support.fuzz.assert_stopped_quietly``), print no traceback, leave
no process behind and change no file (hashes of every planted file before and after).
Hypothesis draws a test's cases first; they run after, WORKERS at a time, each in a domain of
its own (``support.fuzz.run_cases``).
The counts go to the terminal summary (``conftest.pytest_terminal_summary``).
"""

import os
import shutil

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
import pytest
from support.environment import isolated_env
from support.fuzz import (
    NAME_TOO_LONG,
    PARAMETERS,
    Case,
    PlantedFiles,
    bad_parameter,
    environment_refused,
    malformed_ros_arguments,
    run_cases,
    signal_at_start_up,
)

EXAMPLES = int(os.environ.get("QC_FUZZ_EXAMPLES", 100))  # >= 100 in CI
NODE_TIME_LIMIT = 30.0
TOOL_TIME_LIMIT = 60.0
WORKERS = int(os.environ.get('QC_FUZZ_WORKERS', 3))  # cases at a time: CI has 2 cores

# no shrinking: a failing case is shown as found, and a run takes a bounded time
fuzz = settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
                phases=[Phase.explicit, Phase.generate],
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.fixture(scope='module')
def planted(tmp_path_factory):
    """Planted files, a small real bag and a truncated copy, WORKERS environments (each a
    domain of its own)."""
    root = tmp_path_factory.mktemp('fuzz_files')
    files = PlantedFiles.make(root)
    bag = os.path.join(files.root, 'good_bag')
    _write_small_bag(bag)
    mcap = next(os.path.join(bag, n) for n in os.listdir(bag) if n.endswith('.mcap'))
    truncated = os.path.join(files.root, 'truncated.mcap')
    with open(mcap, 'rb') as f:
        data = f.read()
    with open(truncated, 'wb') as f:
        f.write(data[:len(data) * 2 // 3])
    logs = tmp_path_factory.mktemp('fuzz_logs')
    envs = [isolated_env(logs) for _ in range(WORKERS)]
    return files, bag, truncated, envs


@pytest.fixture(scope='module')
def scratch(tmp_path_factory):
    """Where the good starts that a signal stops may write (outside the planted files)."""
    return str(tmp_path_factory.mktemp('fuzz_scratch'))


def start_up_classes(entries, signals=True):
    """``(kind, entries, environment, stop)``: kind 'env' runs the drawn entries with a
    ``ROS_DOMAIN_ID`` of non-ASCII digits, 'signal' a good start stopped at a drawn moment
    (unless not ``signals``), 'bad' the entries alone (7 in 10)."""
    kind = st.integers(0, 9).map(
        lambda k: 'env' if k == 0 else 'signal' if k < 3 and signals else 'bad')
    return st.tuples(kind, entries, environment_refused(), signal_at_start_up())


def make_case(name, executable, drawn, bad_args, good_args, time_limit, **more):
    """The Case of a ``start_up_classes`` draw."""
    kind, entries, env, stop = drawn
    if kind == 'signal':
        return Case(name, [executable, *good_args], time_limit, f'stop={stop!r}', stop=stop)
    return Case(name, [executable, *bad_args], time_limit,
                f'entries={entries!r}' + (f', env={env!r}' if kind == 'env' else ''),
                env=env if kind == 'env' else {}, **more)


def _write_small_bag(path):
    from qc_bag.bag_writer import BagWriter
    from qc_common import topics

    layout = topics.state_layout()
    writer = BagWriter(path)
    writer.add_topic('/state', 'sensor_msgs/msg/JointState')
    for k in range(50):
        writer.write('/state', layout.encode(k * 1_000_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                     1_000_000_000 + k * 1_000_000)
    writer.close()


def _executable(package, name):
    from ament_index_python.packages import get_package_prefix

    return os.path.join(get_package_prefix(package), 'lib', package, name)


def _run(planted, cases):
    """Run the drawn cases in the planted files' folder, every check on each."""
    files, _, _, envs = planted
    run_cases(cases, envs, files.root)


def _node_case(planted, table):
    files = planted[0]
    entry = st.one_of(bad_parameter(table), malformed_ros_arguments(files))
    return st.lists(entry, min_size=1, max_size=3)


@pytest.mark.parametrize('package,name', [('qc_road', 'road'), ('qc_plant', 'plant'),
                                          ('qc_controller', 'controller')])
def test_nodes_refuse_bad_parameters_and_arguments(planted, scratch, package, name):
    own = {'road': [['-p', 'profile:=file', '-p', f'file:={planted[0].fifo}'],
                    ['-p', 'profile:=file', '-p', 'file:=/dev/zero']],
           'plant': [['-p', f'record_bag:={os.path.join(scratch, NAME_TOO_LONG)}'],
                     ['-p', f'record_bag:={planted[0].fifo}']],
           'controller': []}[name]
    cases = []

    bad = _node_case(planted, PARAMETERS[name])
    if own:
        bad = st.one_of(bad, st.sampled_from(own).map(lambda entry: [entry]))

    @fuzz
    @given(drawn=start_up_classes(bad))
    def case(drawn):
        args = ['--ros-args'] + [token for entry in drawn[1] for token in entry]
        cases.append(make_case(name, _executable(package, name), drawn, args, [],
                               NODE_TIME_LIMIT))
    case()
    _run(planted, cases)


def test_live_refuses_bad_parameters_and_arguments(planted):
    files = planted[0]
    table = PARAMETERS['live']
    cases = []

    @fuzz
    @given(drawn=start_up_classes(st.tuples(
        bad_parameter(table),
        st.lists(st.one_of(bad_parameter(table), malformed_ros_arguments(files)), max_size=2))))
    def case(drawn):
        # always one bad port: a parameter file the live node declares nothing of is valid
        bad, others = drawn[1]
        args = ['--ros-args', *bad] + [token for entry in others for token in entry]
        cases.append(make_case('live', _executable('qc_live', 'live'), drawn, args,
                               ['--ros-args', '-p', 'port:=0'], NODE_TIME_LIMIT))
    case()
    _run(planted, cases)


def test_tuner_refuses_bad_parameters_arguments_and_outputs(planted, scratch):
    files, bag, _, _ = planted
    outputs = st.sampled_from([
        ['-p', f'output:={os.path.join(files.root, NAME_TOO_LONG)}.yaml'],
        ['-p', f'output:={files.fifo}'], ['-p', f'checkpoint:={files.fifo}'],
        ['-p', f'checkpoint:={files.garbage}', '-p', 'resume:=true'],
        ['-p', f'checkpoint:={files.edited_checkpoint}', '-p', 'resume:=true'],
        ['-p', f'output:={files.directory}'], ['-p', f'output:={files.existing_file}'],
        ['-p', 'output:=/proc/no/such/result.yaml'], ['-p', f'checkpoint:={files.directory}'],
        ['-p', f'best_episode_bag:={files.existing_file}', '-p', 'record_best:=true'],
        ['-p', "output:=''"],
        ['-p', 'roads:=[pothole, cobbles]'], ['-p', 'seed_designs:=[bogus]'],
        ['-p', 'pareto_points:=1'], ['-p', 'travel_limit:=-0.1']])
    entry = st.one_of(bad_parameter(PARAMETERS['tuner']), malformed_ros_arguments(files),
                      outputs)
    cases = []

    @fuzz
    @given(drawn=start_up_classes(st.lists(entry, min_size=1, max_size=3)))
    def case(drawn):
        entries = drawn[1]
        # what keeps a tuning that wrongly ran offline and out of the planted files, for each
        # name the case does not set itself (rcl has no clear rule for a name given twice);
        # an output (and so a checkpoint) of the case's own, as the cases run side by side
        tokens = [token for entry in entries for token in entry]
        given_names = {t.split(':=')[0] for t in tokens if ':=' in t}
        defaults = {'backend': 'offline', 'record_best': 'false',
                    'output': os.path.join(files.root, f'never_written_{len(cases)}.yaml')}
        args = ['--ros-args', *tokens] + [token for name, value in defaults.items()
                                          if name not in given_names
                                          for token in ('-p', f'{name}:={value}')]
        good = ['--ros-args', '-p', 'backend:=offline', '-p', 'record_best:=false', '-p',
                f'output:={os.path.join(scratch, f"tuning_{len(cases)}.yaml")}']
        cases.append(make_case('tuner', _executable('qc_tuner', 'tuner'), drawn, args, good,
                               TOOL_TIME_LIMIT))
    case()
    _run(planted, cases)


def test_record_refuses_bad_options_and_outputs(planted, scratch):
    files = planted[0]
    bad = st.sampled_from([
        ['-o', files.directory], ['-o', files.existing_file], ['-o', '/proc/no/bag'],
        ['--polling-interval', '0'], ['--polling-interval', '-5'], ['--polling-interval', 'x'],
        ['--flush-period', '0'], ['--flush-period', 'nan'], ['--flush-period', 'inf'],
        ['--flush-period', '-1'], ['--qos-profile-overrides-path', files.missing],
        ['--qos-profile-overrides-path', files.garbage],
        ['--qos-profile-overrides-path', files.directory],
        ['--compression-mode', 'bogus'], ['--custom-data', 'novalue'], ['--bogus-option'],
        ['-a', '/state'], ['--ros-args', '-p', 'x:='], ['--ros-args', '-r', '__ns:=//x'],
        ['/bad topic name'], ['--max-bag-size', 'abc'],
        ['-o', os.path.join(files.root, NAME_TOO_LONG)], ['-o', files.fifo],
        ['--qos-profile-overrides-path', files.fifo]])
    neutral = st.sampled_from([['/state'], ['--use-sim-time'], ['--include-hidden-topics']])
    cases = []

    @fuzz
    @given(drawn=start_up_classes(st.tuples(st.lists(bad, min_size=1, max_size=3),
                                            st.lists(neutral, max_size=2))))
    def case(drawn):
        bads, others = drawn[1]
        args = [token for entry in others + bads for token in entry]
        if not any(a.startswith('/') and ' ' not in a for a in args) and '-a' not in args:
            args = ['/state', *args]
        good = ['-o', os.path.join(scratch, f'bag_{len(cases)}'), '/state']
        cases.append(make_case('record', _executable('qc_bag', 'record'), drawn, args, good,
                               TOOL_TIME_LIMIT))
    case()
    _run(planted, cases)


def test_replay_refuses_bad_options_and_files(planted):
    files, bag, truncated, _ = planted
    bad_bags = st.sampled_from([files.missing, files.empty, files.foreign_mcap, files.directory,
                                files.csv, os.path.join(files.root, 'empty.mcap'), files.fifo,
                                files.device, files.long_name])
    bad_options = st.sampled_from([
        ['--rate', '0'], ['--rate', '-1'], ['--rate', 'inf'], ['--rate', 'nan'],
        ['--rate', '1e300'], ['--rate', 'abc'], ['--clock', '0'], ['--clock', '-3'],
        ['--clock', 'nan'], ['--start-offset', '-1'], ['--start-offset', '1e300'],
        ['--start-offset', 'inf'], ['-d', '-1'], ['-d', 'nan'],
        ['--wait-for-subscribers', 'inf'], ['--topics', '/not_in_the_bag'], ['--bogus'],
        ['--storage', 'sqlite3'], ['--ros-args', '-p', 'x:=']])
    cases = []

    @fuzz
    @given(drawn=start_up_classes(st.tuples(st.one_of(bad_bags, st.sampled_from([bag, truncated])),
                                            st.lists(bad_options, max_size=2))))
    def case(drawn):
        path, options = drawn[1]
        if path in (bag, truncated) and not options:
            options = [['--rate', '0']]
        args = [path] + [token for entry in options for token in entry]
        cases.append(make_case('replay', _executable('qc_bag', 'replay'), drawn, args,
                               [bag, '--rate', '0.01'], TOOL_TIME_LIMIT))
    open(os.path.join(files.root, 'empty.mcap'), 'w').close()
    case()
    _run(planted, cases)


def test_report_refuses_bad_files_and_outputs(planted, scratch):
    files, bag, _, _ = planted
    bad_bags = st.sampled_from([files.missing, files.empty, files.foreign_mcap, files.directory,
                                files.csv, files.existing_file, files.fifo, files.long_name])
    outputs = st.sampled_from([['-o', files.existing_file], ['-o', files.directory],
                               ['-o', '/proc/no/report'], ['--bogus'], ['-o', files.long_name]])
    cases = []

    @fuzz
    @given(drawn=start_up_classes(st.tuples(
        st.lists(st.one_of(bad_bags, st.just(bag)), min_size=1, max_size=2),
        st.lists(outputs, max_size=2))))
    def case(drawn):
        paths, options = drawn[1]
        if all(p == bag for p in paths) and not options:
            options = [['-o', files.directory]]
        args = paths + [token for entry in options for token in entry]
        good = [bag, '-o', os.path.join(scratch, f'report_{len(cases)}'), '--quiet']
        cases.append(make_case('report', _executable('qc_analysis', 'report'), drawn, args,
                               good, TOOL_TIME_LIMIT))
    case()
    _run(planted, cases)


@pytest.mark.parametrize('name', ['sil', 'study'])
def test_jobs_refuse_bad_options_before_starting_anything(planted, name):
    files = planted[0]
    common = [['--connect-timeout', '0'], ['--connect-timeout', 'nan'], ['--bogus'],
              ['--run-name', 'a/b'], ['--run-name', '..'], ['--recordings', files.existing_file],
              ['--recordings', '/proc/no/recordings'], ['--run-name', NAME_TOO_LONG],
              ['--recordings', files.fifo]]
    own = {'sil': [['--dt', '0'], ['--dt', 'nan'], ['--dt', '1'], ['--duration', '-1'],
                   ['--duration', 'inf'], ['--tune', 'bogus'], ['--tune-population', '0'],
                   ['--tune-iterations', 'x'], ['--tune-seed', '-1'], ['--roads', 'cobbles'],
                   ['--controllers', 'magic'], ['--tune', 'none', '--controllers', 'tuned']],
           'study': [['--output', files.directory], ['--output', '/proc/no/study.md'],
                     ['--output', files.long_name + '.md']]}[name]
    cases = []

    @fuzz  # no signal class: a good start is a whole job with its node set
    @given(drawn=start_up_classes(st.lists(st.sampled_from(common + own), min_size=1,
                                           max_size=3), signals=False))
    def case(drawn):
        never_made = os.path.join(files.root, f'recordings_never_made_{len(cases)}')
        args = ['--recordings', never_made] + [token for entry in drawn[1] for token in entry]
        cases.append(make_case(name, _executable('qc_bringup', name), drawn, args, [],
                               TOOL_TIME_LIMIT, absent=(never_made,)))
    case()
    _run(planted, cases)


def test_ros2_command_refuses_bad_arguments_and_files(planted, tmp_path_factory):
    files = planted[0]
    scratch = tmp_path_factory.mktemp('fuzz_ros2')
    ros2 = shutil.which('ros2')
    usage = st.sampled_from([['bogus'], ['topic', 'bogus'], ['param', 'get'], ['param', 'set',
                             '/n'], ['bag', 'info'], ['topic', 'hz'], ['run'], ['bag', 'play'],
                             ['topic', 'echo', '/x', 'not/a/Type'], ['node', 'list'],
                             ['param', 'list'], ['topic', 'list']])
    bogus = st.text('abcdefghijklmnopqrstuvwxyz-', min_size=1, max_size=8).map(
        lambda text: '--bogus-' + text)
    with_bogus = st.tuples(usage, st.lists(bogus, min_size=1, max_size=2)).map(
        lambda t: (t[0] + t[1], (2,)))
    bad_bags = st.sampled_from([files.missing, files.empty, files.foreign_mcap, files.directory])
    magic = b'\x89MCAP0\r\n'
    random_bag = st.tuples(st.booleans(), st.binary(max_size=4000))
    cases = []

    def random_file(case):
        """A file of the case's own (the cases run after they are all drawn)."""
        with_magic, data = case
        path = scratch / f'random_{len(cases)}.mcap'
        path.write_bytes((magic if with_magic else b'') + data)
        return ['bag', 'info', str(path)], (1, 2)

    @fuzz
    @given(case_args=st.one_of(with_bogus, bad_bags.map(lambda p: (['bag', 'info', p], (1, 2))),
                               random_bag.map(lambda bag: ('random', bag))))
    def case(case_args):
        args, codes = random_file(case_args[1]) if case_args[0] == 'random' else case_args
        cases.append(Case('ros2', [ros2, *args], TOOL_TIME_LIMIT, f'case_args={case_args!r}',
                          codes))
    case()
    _run(planted, cases)
