"""``--help`` and ``-h`` on the node executables, as a user types them: the usage and every
parameter the node declares (as the parameter files of qc_bringup/config list them: the nodes'
own defaults) with its default and what it is, exit 0 at once, nothing started; a help flag
among the ROS arguments is the node's business, not the program's."""

import os
import subprocess

import pytest
import yaml

from qc_bringup.run_setup import config_dir
from qc_common.overrides import flat_parameters
from qc_common.usage import help_requested


def config_parameters(node):
    with open(os.path.join(config_dir(), f'{node}.yaml'), encoding='utf-8') as f:
        return flat_parameters(yaml.safe_load(f)[f'/**/{node}']['ros__parameters'])


def listed(stdout):
    """``{name: rest of its line}`` of the parameter lines of a help text."""
    lines = stdout.split('parameters (', 1)[1].splitlines()[1:]
    return {line.split()[0]: line.split(None, 1)[1] for line in lines if line.startswith('  ')}


@pytest.mark.parametrize('package, executable, expected', [
    ('qc_road', 'road', lambda: config_parameters('road')),
    ('qc_plant', 'plant', lambda: config_parameters('plant')),
    ('qc_controller', 'controller', lambda: config_parameters('controller')),
    ('qc_tuner', 'tuner', lambda: {**config_parameters('tuner'), 'workers': ['/'],
                                   'output': 'tuning_result.yaml'}),
    ('qc_live', 'live', lambda: {'namespace': '', 'address': '127.0.0.1', 'port': 8765})])
@pytest.mark.parametrize('flag', ['--help', '-h'])
def test_help_lists_every_parameter_and_exits_0(ros_env, package, executable, expected, flag):
    proc = subprocess.run(['ros2', 'run', package, executable, flag], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stderr == '', proc.stderr[-2000:]
    assert proc.stdout.startswith(f'usage: ros2 run {package} {executable} [--ros-args')
    lines = listed(proc.stdout)
    for name, value in expected().items():
        assert name in lines, f'{name} missing from {executable} --help'
        default, _, what = lines[name].partition(': ')
        assert what.strip(), f'{name} has no description'
        if isinstance(value, bool):
            assert default.startswith(str(value).lower()), (name, default)
        elif isinstance(value, str):
            assert default.startswith(repr(value)), (name, default)
        elif isinstance(value, (int, float)):
            assert float(default.split()[0]) == pytest.approx(float(value), rel=1e-5), name


@pytest.mark.parametrize('argv, wanted', [
    (['plant', '--help'], True),
    (['plant', '-h', '--ros-args', '-p', 'dt:=0.001'], True),
    (['plant', '--ros-args', '-p', 'dt:=0.001'], False),
    (['plant', '--ros-args', '--help'], False),  # rcl's own, among the ROS arguments
    (['plant', '--helpful'], False)])
def test_help_is_asked_only_by_the_programs_own_arguments(argv, wanted):
    assert help_requested(argv) is wanted
