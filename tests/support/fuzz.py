"""What the executable fuzz tests share: bad values by kind of parameter, the files a user may
hand an executable by mistake, one run of an executable with every check a bad input needs
(exit code, no traceback, time limit, no process left behind, no file changed), Ctrl-C or
SIGTERM at a drawn moment of its start, and the drawn cases run several at a time."""

import collections
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
import hashlib
import os
import queue
import re
import signal
import subprocess
import threading
import time

from hypothesis import strategies as st

CASES_RUN = collections.Counter()
"""Cases run per executable, for the terminal summary."""

# The kinds of a parameter, and values of the wrong type or out of any range there is for it,
# as they are typed after `-p NAME:=` (YAML, parsed by rcl).
F, INT, B, C, A4, SA = 'double', 'integer', 'bool', 'choice', 'double[4]', 'string[]'
BOUNDS, SEEDS = 'double[2] lower < upper', 'integer[] seeds'
BAD_VALUES = {
    F: ['abc', "''", 'true', '[1.0, 2.0]', '.nan', '.inf', '-.inf', '1e300', '-1e300', '12'],
    INT: ['abc', '1.5', 'true', '1e300', '-99999999999', '99999999999', '[1, 2]', '.nan'],
    B: ['maybe', '3', '1.5', '[true]', "''"],
    C: ['not_a_choice', '3', 'true', '[a, b]', '1.5'],
    A4: ['[1.0, 2.0]', '[.nan, 0.0, 0.0, 0.0]', '[.inf, 1.0, 1.0, 1.0]', '[a, b, c, d]', '3.0',
         '[1, 2, 3, 4]', '[1.0, 2.0, 3.0, 4.0, 5.0]'],
    SA: ['3', '[/a, /a]', '[1.5]'],
    BOUNDS: ['[1.0]', '[0.0, 1.0]', '[-1.0, 5.0]', '[5.0, 1.0]', '[.nan, 1.0]', '[a, b]', '3.0',
             '[1.0, .inf]'],
    # the tuner's road.seed is 1 unless set: a validation road must be another
    SEEDS: ['[1]', '[-1]', '[9001, 9001]', '[1.5]', '[a]', '3', '[99999999999]'],
}

# Every parameter each executable declares, by kind (written from the README's parameter
# tables, not read from the nodes).
_VEHICLE = {name: F for name in ('sprung_mass', 'unsprung_mass', 'suspension_stiffness',
                                 'tire_stiffness', 'suspension_damping', 'tire_damping')}
_ROAD = {'amplitude': F, 'frequency': F, 'length': F, 'seed': INT, 'spatial_frequency_max': F,
         'spatial_frequency_min': F, 'speed': F, 'start_time': F, 'profile': C, 'iso_class': C}
PARAMETERS = {
    'road': _ROAD,
    'plant': {**_VEHICLE, 'divergence_limit': F, 'dt': F, 'duration': F, 'input_timeout': F,
              'real_time_factor': F, 'road_force_gain': F, 'road_preview': INT, 'road_input': C,
              'vehicle': C, 'autostart': B},
    'controller': {'gains': A4, 'lqr_q_diag': A4, 'lqr_r': F, 'state_convention': C,
                   'vehicle': C},
    'tuner': {**_VEHICLE, **{f'road.{name}': kind for name, kind in _ROAD.items()},
              'answer_timeout': F, 'c1': F, 'c2': F, 'connect_timeout': F,
              'divergence_limit': F, 'dt': F, 'duration': F, 'episode_timeout': F,
              'force_limit': F, 'road_holding_weight': F, 'travel_limit': F,
              'velocity_clamp': F, 'iterations': INT, 'pareto_points': INT, 'population': INT,
              'runs': INT, 'seed': INT, 'backend': C, 'boundary': C, 'itse_signal': C,
              'objective': C, 'search_space': C, 'state_convention': C, 'variant': C,
              'vehicle': C, 'iwm_average': B, 'no_lift_off': B, 'overwrite': B,
              'record_best': B, 'resume': B, 'lower_bounds': A4, 'upper_bounds': A4,
              'workers': SA, 'refine_iterations': INT, 'offline_first': B,
              'skyhook_bounds': BOUNDS, 'validation_seeds': SEEDS, 'score_from': C},
    # the live view's port; its address and namespace are strings a bad value of which
    # (a host name to look up, a valid namespace) could serve instead of failing
    'live': {'port': INT},
}


def bad_parameter(table):
    """``['-p', 'NAME:=VALUE']`` with a value NAME can never take."""
    return st.sampled_from(sorted(table)).flatmap(
        lambda name: st.sampled_from(BAD_VALUES[table[name]]).map(
            lambda value: ['-p', f'{name}:={value}']))


def malformed_ros_arguments(files):
    """ROS arguments rcl cannot parse, and parameter files that cannot be read or hold bad
    values (an empty file is a valid one: no parameters)."""
    return st.sampled_from([
        ['-p', 'dt:='], ['-p', ':=1.0'], ['-p'], ['-r', '__ns:=//bad'], ['-r', '__node:=a b'],
        ['--params-file', files.missing], ['--params-file', files.garbage],
        ['--params-file', files.directory],
        ['--params-file', files.bad_values], ['--log-level', 'shouting'],
        ['--params-file', files.fifo], ['--params-file', files.device],
        ['--params-file', files.long_name], ['-r', f'__ns:=/{"n" * 300}/'],
        ['-r', f'__node:={"n" * 300}']])


NAME_TOO_LONG = 'x' * 300
"""A file name no Linux file system takes (NAME_MAX is 255 bytes)."""

NON_ASCII_DIGITS = ['²', '٣', '1²', '௫', '①']
"""Characters ``str.isdigit()`` takes for digits and ``int()`` refuses or reads otherwise."""


def environment_refused():
    """``{'ROS_DOMAIN_ID': ...}`` that no executable can start with."""
    return st.sampled_from(NON_ASCII_DIGITS).map(lambda digit: {'ROS_DOMAIN_ID': digit})


def signal_at_start_up(latest_sec=3.0):
    """``(signal, seconds after the start)``: Ctrl-C or SIGTERM at a moment of start-up."""
    return st.tuples(st.sampled_from([signal.SIGINT, signal.SIGTERM]),
                     st.floats(0.0, latest_sec, allow_nan=False).map(lambda t: round(t, 3)))


@dataclass
class PlantedFiles:
    """Files a user may pass by mistake, made once per module in ``root``."""

    root: str
    missing: str
    empty: str
    garbage: str
    directory: str
    bad_values: str
    foreign_mcap: str
    csv: str
    existing_file: str
    fifo: str
    """A named pipe: an executable that opens it for reading waits for ever."""
    device: str = '/dev/zero'
    """A device that reads for ever."""
    long_name: str = ''
    """A path whose last part is longer than any file system allows."""
    edited_checkpoint: str = ''
    """A tuner checkpoint edited by hand into nonsense (JSON of the wrong shape)."""

    @classmethod
    def make(cls, root):
        root = str(root)
        paths = {name: os.path.join(root, name) for name in (
            'missing.yaml', 'empty.yaml', 'garbage.yaml', 'a_directory', 'bad_values.yaml',
            'foreign.mcap', 'road.csv', 'existing.txt')}
        for name, text in (('empty.yaml', ''), ('garbage.yaml', '{{{: [\n'),
                           ('bad_values.yaml', '/**:\n  ros__parameters:\n    dt: -1.0\n'
                                               '    amplitude: 9.0\n    gains: [1.0]\n'
                                               '    population: 0\n'),
                           ('road.csv', 'not,a,road\n1,2,3\n'),
                           ('existing.txt', 'made by the user\n')):
            with open(paths[name], 'w') as f:
                f.write(text)
        with open(paths['foreign.mcap'], 'wb') as f:
            f.write(os.urandom(512))
        os.makedirs(os.path.join(paths['a_directory'], 'inside'))
        with open(os.path.join(paths['a_directory'], 'inside', 'keep.txt'), 'w') as f:
            f.write('a user file\n')
        fifo = os.path.join(root, 'a_fifo')
        os.mkfifo(fifo)
        edited = os.path.join(root, 'edited.checkpoint.json')
        with open(edited, 'w') as f:
            f.write('{"version": 1, "iteration": -5, "settings": [], "episodes": "nope", '
                    '"pbest_costs": [1.0]}\n')
        return cls(root, paths['missing.yaml'], paths['empty.yaml'], paths['garbage.yaml'],
                   paths['a_directory'], paths['bad_values.yaml'], paths['foreign.mcap'],
                   paths['road.csv'], paths['existing.txt'], fifo,
                   long_name=os.path.join(root, NAME_TOO_LONG), edited_checkpoint=edited)


def snapshot(root) -> dict:
    """{relative path: sha256} of every file under ``root`` (directories as ``/``)."""
    result = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs:
            result[os.path.relpath(os.path.join(folder, name), root) + '/'] = ''
        for name in files:
            path = os.path.join(folder, name)
            if not os.path.isfile(path):  # the planted FIFO: reading it would block
                result[os.path.relpath(path, root)] = 'not a regular file'
                continue
            with open(path, 'rb') as f:
                result[os.path.relpath(path, root)] = hashlib.sha256(f.read()).hexdigest()
    return result


@dataclass
class Run:
    command: list
    code: int
    output: str
    seconds: float


def run_executable(command, env, cwd, timeout_sec, stop=None) -> Run:
    """Run ``command`` in a process group of its own; fail the test if it outlives
    ``timeout_sec`` or leaves a process of its group behind. ``stop``: ``(signal, seconds)``,
    the signal sent to the group that long after the start (the moment is the input under
    test, not a wait for anything)."""
    started = time.monotonic()
    process = subprocess.Popen(command, env=env, cwd=cwd, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                               start_new_session=True)
    if stop is not None:
        signum, after_sec = stop
        try:
            process.wait(timeout=after_sec)  # ended by itself first: nothing to send
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signum)
    try:
        output, _ = process.communicate(timeout=timeout_sec)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        output, _ = process.communicate()
        raise AssertionError(f'{command} still ran after {timeout_sec} s:\n'
                             f'{output.decode(errors="replace")[-2000:]}') from None
    seconds = time.monotonic() - started
    deadline = time.monotonic() + 5.0
    while True:  # the group is gone once its last process has exited
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        if time.monotonic() > deadline:
            os.killpg(process.pid, signal.SIGKILL)
            raise AssertionError(f'{command} left a process of its group running')
        time.sleep(0.05)
    return Run(command, process.returncode, output.decode(errors='replace'), seconds)


def assert_refused(run: Run, codes=(2,)) -> None:
    """The run ended with one of ``codes``, with no traceback and, for a refusal (2), an error
    line naming what was wrong."""
    shown = f'{run.command}\n--- output ---\n{run.output[-3000:]}'
    assert 'Traceback' not in run.output, shown
    assert run.code in codes, f'exit code {run.code}: {shown}'
    if run.code == 2:
        errors = [line for line in run.output.splitlines() if 'error' in line.lower()]
        assert errors, shown


# A traceback that may only come before the program's own code runs: Ctrl-C while CPython
# starts (site) or while setuptools' console-script wrapper looks up the entry point. From the
# entry module on (``executables.py``), SIGINT is held (``qc_common.interrupts``).
_FRAME = re.compile(r'^\s*File "([^"]+)", line \d+', re.M)
_BEFORE_OWN_CODE = ('/executables.py', '/qc_common/interrupts.py', '/qc_ros2cli/__init__.py')


def _project_frames(output) -> list:
    # the console-script wrappers (``lib/qc_plant/plant``, ``bin/ros2``) are no .py files
    return [path for path in _FRAME.findall(output)
            if '/qc_' in path and path.endswith('.py') and not path.endswith(_BEFORE_OWN_CODE)]


def assert_stopped_quietly(run: Run) -> None:
    """A run stopped by Ctrl-C or SIGTERM during its start: exit 0 or 130 (128 + SIGINT; 2,
    ros2cli's status for SIGINT, while ``ros2 run`` is still the stand-in), or ended by the
    signal itself before Python took it (-2, -15); no traceback from the program's own code, no
    error line, no "Exception ignored"."""
    shown = f'{run.command}\n--- output ---\n{run.output[-3000:]}'
    python_start = 'Fatal Python error: init_import_site' in run.output  # exits 1
    codes = (0, 2, 130, -signal.SIGINT, -signal.SIGTERM) + ((1,) if python_start else ())
    assert run.code in codes, f'exit code {run.code}: {shown}'
    if 'Traceback' in run.output or python_start:
        assert run.output.rstrip().endswith('KeyboardInterrupt'), shown
        assert not _project_frames(run.output), shown
        return
    noise = [line for line in run.output.splitlines()
             if re.search(r'error|Failed|Exception ignored', line, re.I)]
    assert not noise, shown


@dataclass
class Case:
    """One drawn bad input: the command, what its run must show, the drawn arguments."""

    name: str
    """The executable, for ``CASES_RUN``."""
    command: list
    time_limit: float
    drawn: str
    codes: tuple = (2,)
    absent: tuple = ()
    """Paths the run must not make."""
    env: dict = field(default_factory=dict)
    """Set over the worker's environment."""
    stop: tuple = None
    """``(signal, seconds)`` to stop the run at a moment of its start (``run_executable``);
    then it must stop quietly (``assert_stopped_quietly``) instead of refusing."""


def run_cases(cases, envs, root, cwd=None) -> None:
    """Run ``cases`` (in ``cwd``, ``root`` unless given) ``len(envs)`` at a time, each with an
    environment of ``envs`` no case running alongside it has (a domain of its own). Each case
    gets every check of a single run: ``run_executable``, ``assert_refused``, no path of its
    ``absent`` made, every file under ``root`` after it as before it (a change fails the case
    that made it and those that ran alongside it, named in the report); ``root`` after the last
    case as before the first. The passed cases count in ``CASES_RUN``; the test fails with
    every failing case."""
    domains = [env['ROS_DOMAIN_ID'] for env in envs]
    assert len(set(domains)) == len(domains), f'domains shared: {domains}'
    before = snapshot(root)
    free = queue.SimpleQueue()
    for env in envs:
        free.put(env)
    lock = threading.Lock()
    running = set()
    alongside = [set() for _ in cases]  # the cases that ran at some time with each case

    def check(index, case):
        env = free.get()
        with lock:
            for other in running:
                alongside[other].add(index)
                alongside[index].add(other)
            running.add(index)
        try:
            at_start = snapshot(root)
            run = run_executable(case.command, {**env, **case.env}, cwd or root,
                                 case.time_limit, case.stop)
            if case.stop is None:
                assert_refused(run, case.codes)
            else:
                assert_stopped_quietly(run)
            made = [path for path in case.absent if os.path.exists(path)]
            assert not made, f'{case.command} made {made}'
            changed = _changes(at_start, snapshot(root))
            if changed:
                with lock:
                    others = sorted(alongside[index])
                raise AssertionError(f'{case.command} or one of cases {others} running '
                                     f'alongside it changed planted files: {changed}')
            return None
        except Exception as error:  # each failing case is reported, not only the first
            kind = '' if isinstance(error, AssertionError) else f'{type(error).__name__}: '
            drawn = case.drawn if len(case.drawn) <= 500 else case.drawn[:500] + '...'
            return f'case {index} ({drawn}):\n{kind}{error}'
        finally:
            with lock:
                running.discard(index)
            free.put(env)

    with ThreadPoolExecutor(max_workers=len(envs)) as pool:
        results = list(pool.map(check, range(len(cases)), cases))
    CASES_RUN.update(case.name for case, failure in zip(cases, results) if failure is None)
    failures = [failure for failure in results if failure is not None]
    changed = _changes(before, snapshot(root))
    if changed:
        failures.append(f'planted files changed from the first case to the last: {changed}')
    assert not failures, f'{len(cases)} cases run; failed:\n\n' + '\n\n'.join(failures)


def _changes(before, after) -> list:
    """The paths added, removed or changed from snapshot ``before`` to ``after``."""
    return sorted(path for path in before.keys() | after.keys()
                  if before.get(path) != after.get(path))
