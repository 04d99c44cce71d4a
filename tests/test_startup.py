"""The shared start-up path on its own: output checks, option types, one-line errors."""

import argparse
import os
import subprocess
import sys

import pytest

from qc_common.startup import (
    ArgumentParser,
    BadInput,
    check_output,
    entry_point,
    finite_option,
    int_option,
)


def test_an_output_that_exists_is_refused_unless_overwrite(tmp_path):
    mine = tmp_path / 'mine.yaml'
    mine.write_text('user data')
    with pytest.raises(BadInput, match=r"exists already; choose another path or --force"):
        check_output(str(mine), 'output', how_to_overwrite='--force')
    check_output(str(mine), 'output', overwrite=True)
    assert mine.read_text() == 'user data'  # checking writes nothing


def test_a_directory_is_no_file_and_a_file_no_folder(tmp_path):
    with pytest.raises(BadInput, match='is a directory'):
        check_output(str(tmp_path), 'output', overwrite=True)
    (tmp_path / 'f').write_text('x')
    with pytest.raises(BadInput, match='is a file'):
        check_output(str(tmp_path / 'f'), 'bag', overwrite=True, directory=True)
    with pytest.raises(BadInput, match='is not a folder'):
        check_output(str(tmp_path / 'f' / 'below.yaml'), 'output')


def test_an_empty_folder_may_be_written_into_and_a_filled_one_not(tmp_path):
    empty = tmp_path / 'empty'
    empty.mkdir()
    check_output(str(empty), 'report folder', directory=True)
    (empty / 'note.txt').write_text('x')
    with pytest.raises(BadInput, match='exists already'):
        check_output(str(empty), 'report folder', directory=True)


def test_missing_parents_are_fine_when_they_can_be_made(tmp_path):
    check_output(str(tmp_path / 'a' / 'b' / 'out.yaml'), 'output')
    assert os.listdir(tmp_path) == []
    with pytest.raises(BadInput, match="cannot be created in '/proc'"):
        check_output('/proc/no/such/out.yaml', 'output')
    with pytest.raises(BadInput, match='is empty'):
        check_output('', 'output')


@pytest.mark.parametrize('text', ['nan', 'inf', '-inf', '0', '-1', '1e300', 'abc'])
def test_finite_option_refuses_what_is_not_a_finite_number_in_range(text):
    parse = finite_option('--rate', 0.0, 1e6, low_open=True)
    with pytest.raises(argparse.ArgumentTypeError, match=r"--rate '.*'"):
        parse(text)
    assert parse('2.5') == 2.5 and parse('1e6') == 1e6


def test_int_option_names_the_range():
    parse = int_option('--seed', 0, 9)
    assert parse('9') == 9
    for text, match in (('10', 'from 0 to 9'), ('1.5', 'not a whole number')):
        with pytest.raises(argparse.ArgumentTypeError, match=match):
            parse(text)


def test_argument_errors_are_one_line_and_exit_2(capsys):
    parser = ArgumentParser(prog='tool')
    parser.add_argument('--n', type=int_option('--n', 1, 3))
    with pytest.raises(SystemExit) as stop:
        parser.parse_args(['--n', '7'])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('tool: error: ') and "'7'" in err


def test_entry_point_turns_bad_input_and_rcl_errors_into_one_line(capsys):
    from rclpy.exceptions import InvalidParameterValueException

    from qc_common.rclpy_private import RCLError

    def raising(exc):
        @entry_point('tool')
        def main():
            raise exc
        return main()

    cases = [(BadInput('output x is bad'), 'tool: error: output x is bad'),
             (RCLError("Couldn't parse rule: '-p x:='. Error: error not set, at "
                       '/project/src/rcl/arguments.c:352'),
              "tool: error: bad ROS arguments: Couldn't parse rule: '-p x:='"),
             (InvalidParameterValueException('dt', -1.0, 'out of range'), 'tool: error: bad '
                                                                          'parameter: ')]
    for exc, expected in cases:
        assert raising(exc) == 2
        err = capsys.readouterr().err
        assert err.startswith(expected) and err.count('\n') == 1, err
        assert '/project/src' not in err


# What each executable's module imports before it reads its input: python-control (matplotlib
# with it), scipy.signal and the study's numerics cost 0.3-2 s of CPU at every start, and are
# imported only when the work needs them, so bad input is refused at once.
@pytest.mark.parametrize('module, not_yet', [
    ('qc_controller.controller_node', ['control', 'matplotlib']),
    ('qc_tuner.tuner_node', ['control', 'matplotlib', 'scipy.signal', 'qc_tuner.pipeline']),
    ('qc_bringup.study', ['qc_analysis.paper_study', 'matplotlib', 'scipy.signal']),
    ('qc_bringup.sil', ['qc_analysis.report', 'matplotlib']),
])
def test_an_executable_imports_its_numerics_only_when_its_work_needs_them(module, not_yet):
    code = (f'import sys, {module}; '
            f'print(",".join(m for m in {not_yet!r} if m in sys.modules))')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == '', f'{module} imports {done.stdout.strip()} at start'
