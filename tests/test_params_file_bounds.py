"""Issue 33, item 18: a ``--params-file`` that rcl would take minutes over is refused before rcl
reads it, and a Ctrl-C while a program starts ends it at once.

rcl's parse of a parameter file takes time quadratic in its nesting depth (a 500 KB file of
flow maps 100 000 deep held a node's start for 96 s), in its number of parameters and in the
length of a list of numbers. ``qc_common.startup.check_params_files`` bounds the size, the
depth and the number of entries, read from yaml's linear event stream; the nodes are run as a
user runs them (``ros2 run``), each in a process group of its own that the test stops.
"""

import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from qc_common.startup import (
    MAX_PARAMS_DEPTH,
    MAX_PARAMS_ENTRIES,
    MAX_PARAMS_FILE_BYTES,
    BadInput,
    check_params_files,
    params_shape_problem,
)

CONFIG_DIR = os.path.join(os.path.dirname(__file__), '..', 'src', 'qc_bringup', 'config')
EXECUTABLES = [('qc_road', 'road'), ('qc_plant', 'plant'), ('qc_controller', 'controller'),
               ('qc_tuner', 'tuner')]
TIMEOUT = 60.0  # a bound on a start (two seconds when idle), far below rcl's 96 s of parsing


def flow_maps(depth):
    """The issue's file: ``{a: {a: ... 1}}``, ``depth`` maps deep."""
    return '{a: ' * depth + '1' + '}' * depth


def block_maps(depth):
    """``depth`` maps nested by indentation, the last holding one parameter."""
    return ''.join(' ' * level + f'k{level}:\n' for level in range(depth - 1)) + \
        ' ' * (depth - 1) + 'last: 1\n'


def flow_lists(depth):
    return '[' * depth + '1' + ']' * depth


def numbers(count):
    """A parameter file of one list of ``count`` integers: ``count`` + 7 entries (the top map,
    ``/**``, its map, ``ros__parameters``, its map, ``p`` and the list)."""
    return '/**:\n  ros__parameters:\n    p: [' + ','.join(['1'] * count) + ']\n'


def written(tmp_path, text, name='params.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def refusal(argv):
    """The one line ``check_params_files`` refuses ``argv`` with, or '' if it accepts it."""
    try:
        check_params_files(argv)
    except BadInput as exc:
        return str(exc)
    return ''


def test_the_projects_parameter_files_are_accepted():
    files = [os.path.join(CONFIG_DIR, name) for name in sorted(os.listdir(CONFIG_DIR))
             if name.endswith('.yaml')]
    assert len(files) >= 4
    for path in files:
        assert refusal(['node', '--ros-args', '--params-file', path]) == '', path


@pytest.mark.parametrize('nest', [flow_maps, block_maps, flow_lists])
def test_nesting_deeper_than_the_bound_is_refused_naming_the_file_and_the_bound(tmp_path, nest):
    deepest = written(tmp_path, nest(MAX_PARAMS_DEPTH), 'deepest.yaml')
    assert refusal(['--params-file', deepest]) == ''
    too_deep = written(tmp_path, nest(MAX_PARAMS_DEPTH + 1), 'too_deep.yaml')
    assert refusal(['--params-file', too_deep]) == (
        f'--params-file {too_deep!r} nests maps and lists more than {MAX_PARAMS_DEPTH} levels '
        f'deep; at most {MAX_PARAMS_DEPTH} are read: name a YAML parameter file')


def test_more_entries_than_the_bound_are_refused(tmp_path):
    most = written(tmp_path, numbers(MAX_PARAMS_ENTRIES - 7), 'most.yaml')
    assert params_shape_problem(most) == ''
    too_many = written(tmp_path, numbers(MAX_PARAMS_ENTRIES - 6), 'too_many.yaml')
    assert refusal(['--params-file', too_many]) == (
        f'--params-file {too_many!r} holds more than {MAX_PARAMS_ENTRIES} keys, values and list '
        f'items; at most {MAX_PARAMS_ENTRIES} are read: name a YAML parameter file')


def test_a_file_above_the_size_bound_is_refused_before_it_is_read(tmp_path):
    value = '/**:\n  ros__parameters:\n    note: "{}"\n'
    largest = written(tmp_path, value.format('x' * (MAX_PARAMS_FILE_BYTES - len(value) + 2)))
    assert os.path.getsize(largest) == MAX_PARAMS_FILE_BYTES
    assert refusal(['--params-file', largest]) == ''
    with open(largest, 'a') as f:
        f.write('\n')
    assert refusal(['--params-file', largest]) == (
        f'--params-file {largest!r} is {MAX_PARAMS_FILE_BYTES + 1} bytes; at most '
        f'{MAX_PARAMS_FILE_BYTES} are read: name a YAML parameter file')


def test_the_issues_file_is_refused_in_a_moment(tmp_path):
    # 500 KB, 100 000 deep: rcl took 96 s over it. Its size alone refuses it; its depth would
    # too, and the scan stops at level 33: a generous bound still fails a parse of the whole
    # file (PyYAML's recursive composer, or anything quadratic).
    path = written(tmp_path, flow_maps(100_000))
    assert refusal(['--params-file', path]).startswith(f'--params-file {path!r} is 500001 bytes')
    started = time.process_time()
    assert 'more than 32 levels deep' in params_shape_problem(path)
    assert time.process_time() - started < 5.0


@pytest.mark.parametrize('text', ['{a: [1, 2', '/**:\n\tros__parameters: {}\n', '\x00\x01'])
def test_a_file_that_is_not_yaml_is_left_to_rcl(tmp_path, text):
    # rcl says what is wrong with it, in its own words (tests/test_hardening.py)
    assert params_shape_problem(written(tmp_path, text)) == ''


def test_nesting_too_deep_is_refused_even_if_the_yaml_breaks_later(tmp_path):
    # the scan never reads as far as the error: the file is refused on its depth alone
    path = written(tmp_path, flow_maps(1000)[:-1])
    assert 'levels deep' in params_shape_problem(path)


def start(env, command):
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def stop(proc):
    """SIGINT to the process group (by its PID), then its exit status."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
    return proc.wait(TIMEOUT)


def finish(proc, timeout=TIMEOUT):
    """``(status, stdout, stderr)`` of ``proc``; a run still going after ``timeout`` fails."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop(proc)
        pytest.fail(f'{proc.args} still ran after {timeout} s')
    return proc.returncode, out, err


def run_refused(env, package, executable, path):
    """The stderr of ``ros2 run PACKAGE EXECUTABLE`` given the ``--params-file`` ``path``,
    which it must refuse (exit 2) with nothing on stdout; one it accepted would start the node,
    still running at the test's bound."""
    proc = start(env, ['ros2', 'run', package, executable, '--ros-args', '--params-file', path])
    try:
        code, out, err = finish(proc)
    finally:
        stop(proc)
    assert (code, out) == (2, ''), (code, out, err)
    return err


@pytest.mark.parametrize('package, executable', EXECUTABLES, ids=lambda e: str(e))
def test_a_node_given_nesting_too_deep_exits_2_at_once_in_one_line(ros_env, tmp_path, package,
                                                                   executable):
    # 50 000 deep, 250 KB: within the size bound; rcl's parse takes it 20 s
    path = written(tmp_path, flow_maps(50_000))
    assert run_refused(ros_env, package, executable, path) == (
        f'{executable}: error: --params-file {path!r} nests maps and lists more than '
        f'{MAX_PARAMS_DEPTH} levels deep; at most {MAX_PARAMS_DEPTH} are read: name a YAML '
        f'parameter file\n')


def test_a_node_given_the_issues_file_exits_2_at_once_in_one_line(ros_env, tmp_path):
    path = written(tmp_path, flow_maps(100_000))
    assert run_refused(ros_env, 'qc_plant', 'plant', path) == (
        f'plant: error: --params-file {path!r} is 500001 bytes; at most '
        f'{MAX_PARAMS_FILE_BYTES} are read: name a YAML parameter file\n')


def test_a_node_given_a_long_list_of_numbers_exits_2_at_once(ros_env, tmp_path):
    # 100 000 integers, 200 KB: rcl's parse takes it 20 s (quadratic in the list's
    # length)
    path = written(tmp_path, numbers(100_000))
    assert run_refused(ros_env, 'qc_plant', 'plant', path) == (
        f'plant: error: --params-file {path!r} holds more than {MAX_PARAMS_ENTRIES} keys, '
        f'values and list items; at most {MAX_PARAMS_ENTRIES} are read: name a YAML parameter '
        f'file\n')


def maps(pid):
    try:
        with open(f'/proc/{pid}/maps') as f:
            return f.read()
    except OSError:  # already gone
        return None


def wait_until_importing(proc, library):
    """Until ``library`` (a shared object the node's module loads as it is imported) is mapped
    into the process: it is then past the console-script wrapper, in its own start-up."""
    deadline = time.monotonic() + TIMEOUT
    while True:
        mapped = maps(proc.pid)
        if mapped is None or library in mapped:
            return mapped is not None
        assert time.monotonic() < deadline, f'{library} never loaded'
        time.sleep(0.002)


@pytest.mark.parametrize('package, executable', EXECUTABLES[1:3], ids=lambda e: str(e))
def test_a_ctrl_c_during_start_up_ends_the_node_at_once_and_quietly(ros_env, package,
                                                                    executable):
    # numpy's core is loaded early in the node module's import, a second before the node is
    # up: a Ctrl-C from then on ends the process at once (130, nothing printed) or, had the
    # start already got past its import, between two steps of it (0), never after a wait for
    # the whole start.
    proc = start(ros_env, ['ros2', 'run', package, executable])
    try:
        assert wait_until_importing(proc, '_multiarray_umath'), finish(proc)
        os.killpg(proc.pid, signal.SIGINT)
        code, out, err = finish(proc, timeout=10.0)
    finally:
        stop(proc)
    assert not re.search(r'Traceback|error|Failed|Exception ignored', out + err, re.I), err
    assert code in (0, 130), (code, out, err)
    if code == 130:
        assert (out, err) == ('', '')


def test_a_ctrl_c_while_the_entry_module_is_imported_does_not_wait_for_the_import(tmp_path):
    # The import takes 60 s here; the Ctrl-C comes at its start. Held, it would end the
    # program only once the import was done (the test's 30 s bound fails that).
    (tmp_path / 'slow_module.py').write_text(textwrap.dedent('''
        import os, signal, time
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(60)
        def main(argv=None):
            print('main ran')
            return 0
    '''))
    proc = subprocess.Popen([sys.executable, '-c', textwrap.dedent(f'''
        import sys
        sys.path.insert(0, {str(tmp_path)!r})
        from qc_common.interrupts import lazy_main
        sys.exit(lazy_main('slow_module')())
    ''')], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        code, out, err = finish(proc, timeout=30.0)
    finally:
        stop(proc)
    assert (code, out, err) == (130, '', '')
