"""Fixtures for tests that run the real node executables over DDS.

Each DDS test gets its own ROS_DOMAIN_ID, discovery limited to this host, ROS_LOG_DIR in its tmp
dir, and stops every process it started (SIGINT to the process group, by PID).
"""

import os

import pytest
from support.environment import isolated_env
from support.fuzz import CASES_RUN

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def _project_environment():
    from qc_common.node_main import check_environment
    assert check_environment() == ''


_project_environment()  # the test process's own clients use the nodes' DDS settings too

@pytest.fixture
def ros_env(tmp_path):
    """Environment for the processes of one test: its own domain, local discovery, logs."""
    return isolated_env(tmp_path / 'ros_log')


@pytest.fixture
def ros_node(ros_env):
    """An rclpy node (with a LockstepSpinner) in the test's domain, in its own context."""
    import rclpy

    from qc_common.spin import make_hot_group, spinner_for

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('test_client', context=context)
    spinner = spinner_for(node, make_hot_group())
    yield node, spinner
    spinner.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture
def start_set(ros_env, tmp_path):
    """Start road, plant and controller of a namespace with ``ros2 run``; all stopped after."""
    from qc_client.processes import SetProcesses

    started = []

    def start(namespace='', road=None, plant=None, controller=None, config_dir=None):
        sil_set = SetProcesses(namespace, road=road, plant=plant, controller=controller,
                               log_dir=str(tmp_path), env=ros_env, config_dir=config_dir)
        started.append(sil_set)
        return sil_set

    yield start
    for sil_set in started:
        sil_set.stop()


@pytest.fixture
def start_node(ros_env, tmp_path):
    """Start one executable with ``ros2 run``; stopped after the test."""
    from qc_client import processes

    started = []

    def start(package, executable, args=()):
        node = processes.start_node(package, executable, args,
                                    str(tmp_path / f'{executable}_{len(started)}.log'), ros_env)
        started.append(node)
        return node

    yield start
    for node in started:
        node.stop()


def pytest_terminal_summary(terminalreporter):
    """The bad-input fuzz tests' case counts, per executable (docs/reliability.md)."""
    if CASES_RUN:
        terminalreporter.write_line('bad-input fuzz cases run: ' + ', '.join(
            f'{name} {count}' for name, count in sorted(CASES_RUN.items())))
