"""Safe defaults: discovery stays on this host unless asked, and a run writes nothing outside the
folder the user names for its output (and ROS_LOG_DIR)."""

import os
import subprocess

from qc_client.processes import ros_args
from qc_common.node_main import check_environment


def files_under(root):
    return {os.path.join(d, f) for d, _, names in os.walk(root) for f in names}


def test_discovery_stays_local_unless_the_user_chose_otherwise():
    environ = {}
    assert check_environment(environ) == ''
    assert environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    chosen = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    check_environment(chosen)
    assert chosen['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


def test_the_tuner_writes_only_into_its_output_folder(ros_env, tmp_path):
    cwd, out, logs = tmp_path / 'cwd', tmp_path / 'out', tmp_path / 'ros_log'
    cwd.mkdir()
    env = dict(ros_env, ROS_LOG_DIR=str(logs), HOME=str(tmp_path / 'home'))
    before = files_under(tmp_path)
    result = subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', *ros_args('', {
        'backend': 'offline', 'population': 3, 'iterations': 2,
        'output': str(out / 'tune.yaml')})], cwd=cwd, env=env, capture_output=True, text=True,
        timeout=120)
    assert result.returncode == 0, result.stderr
    written = files_under(tmp_path) - before
    # python-control (the baselines' LQR design) imports matplotlib, which keeps its font cache
    # in the user's cache directory, as every matplotlib program does (the controller node too)
    cache = str(tmp_path / 'home' / '.cache' / 'matplotlib')
    outside = {p for p in written if not (p.startswith(str(out)) or p.startswith(str(logs))
                                          or p.startswith(cache))}
    assert outside == set()
    assert {str(out / 'tune.yaml'), str(out / 'tune.yaml.checkpoint.json')} <= written
