"""Refused parameters, bad command lines, and the main job, through the real executables."""

import subprocess

import pytest
from support.episodes import POTHOLE, connect, ros2


@pytest.mark.parametrize('package, executable, override, says', [
    ('qc_plant', 'plant', 'dt:=5.0', 'out of range'),
    ('qc_plant', 'plant', 'dt:=abc', "expecting type 'DOUBLE'"),
    ('qc_plant', 'plant', 'vehicle:=sedan', "allowed: 'paper_as_published', 'table1'"),
    ('qc_controller', 'controller', 'gains:=[1.0]', 'needs exactly 4'),
    ('qc_road', 'road', 'profile:=cobbles', "allowed: 'flat', 'pothole', 'bump', 'rough'"),
])
def test_bad_override_exits_with_one_line(ros_env, package, executable, override, says):
    out = subprocess.run(['ros2', 'run', package, executable, '--ros-args', '-p', override],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and 'Traceback' not in out.stderr, out.stderr


def test_bad_domain_id_is_refused(ros_env):
    env = dict(ros_env, ROS_DOMAIN_ID='999')
    out = subprocess.run(['ros2', 'run', 'qc_road', 'road'], env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and "ROS_DOMAIN_ID='999'" in out.stderr


def test_refused_parameters_keep_old_values(start_set, ros_node, ros_env):
    nodes = start_set(road=POTHOLE, plant={'autostart': False, 'duration': 0.3})
    client = connect(ros_node)
    _, spinner = ros_node
    for node, name, value, says in (
            ('/plant', 'dt', '5.0', 'out of range'),
            ('/plant', 'vehicle', 'sedan', "allowed: 'paper_as_published', 'table1'"),
            ('/plant', 'dt', '0.0010000005', 'whole number of nanoseconds'),
            ('/road', 'profile', 'cobbles', "allowed: 'flat', 'pothole', 'bump', 'rough'"),
            ('/road', 'length', '0.0', 'out of range'),
            ('/controller', 'state_convention', 'relative', "'absolute', 'deflection'"),
            ('/controller', 'lqr_q_diag', '[1.0, -1.0, 1.0, 1.0]', 'must all be >= 0')):
        code, out = ros2(ros_env, spinner, 'param', 'set', node, name, value)
        # (the message, not the exit code: real ros2cli exits 0 on a refused set)
        assert 'parameter failed' in out and says in out, (node, name, out)
    assert client.get_parameters('plant', ['dt', 'vehicle']) == {'dt': 0.001,
                                                                 'vehicle': 'table1'}
    assert client.get_parameters('road', ['profile'])['profile'] == 'pothole'
    # a good change applies from the next episode, and the nodes still run episodes
    code, out = ros2(ros_env, spinner, 'param', 'set', '/plant', 'dt', '0.002')
    assert code == 0, out
    result = client.run_episode(timeout_sec=60.0)
    assert result.status.steps == 150 and result.time[1] == pytest.approx(0.002)
    assert not nodes.exited()


def test_main_job_refuses_unknown_road(ros_env):
    out = subprocess.run(['ros2', 'run', 'qc_bringup', 'sil', '--roads', 'cobbles'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and 'unknown cobbles; allowed: pothole, bump, rough' in out.stderr
