"""Namespaces and node names the tuner is given (``workers``, ``controller``, the nodes of
``tune``) are checked with rclpy's own validators before anything connects: each bad one is
refused with exit 2 and one line naming it and rcl's reason, never a traceback."""

import subprocess

import pytest
from support.refusals import assert_one_line_refusal

from qc_client.processes import ros_args
from qc_common.ros_names import namespace_problem, node_path_problem


@pytest.mark.parametrize('parameters, words', [
    ({'workers': ['bad name!']}, ["workers: 'bad name!'", 'alphanumerics']),
    ({'workers': ['/1car']}, ["'/1car'", 'starts with a number']),
    ({'workers': ['/a//b']}, ["'/a//b'", "repeated '/'"]),
    ({'workers': ['/{x}']}, ["'/{x}'", 'not a ROS namespace']),
    ({'controller': 'bad name!', 'tune': ['/sky:c:0:1']}, ["controller = 'bad name!'",
                                                          'alphanumerics']),
    ({'tune': ['/~:x:0:1']}, ["'/~:x:0:1'", 'not a ROS node name']),
    ({'tune': ['~/controller:x:0:1']}, ['~/controller', 'not a ROS node name']),
    ({'tune': ['/9lives:x:0:1']}, ["'/9lives:x:0:1'"])])
def test_a_bad_name_is_refused_in_one_line(ros_env, tmp_path, parameters, words):
    values = {name: '[' + ', '.join(f"'{e}'" for e in value) + ']'  # quoted, as YAML needs
              if isinstance(value, list) else value for name, value in parameters.items()}
    values['output'] = str(tmp_path / 'out' / 'r.yaml')
    proc = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', values)],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert_one_line_refusal(proc, *words)
    assert not (tmp_path / 'out').exists()


def test_valid_names_pass_as_rcl_takes_them():
    for namespace in ('/', '', '/car0', 'car0', '/fleet/car_1/'):
        assert namespace_problem(namespace) == '', namespace
    for path in ('controller', '/controller', 'sub/my_ctrl'):
        assert node_path_problem(path) == '', path
    assert 'number' in node_path_problem('2fast')
    assert namespace_problem('/a b')
