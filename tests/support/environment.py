"""The environment of the processes a test starts: a domain of its own, local discovery, logs
in the test's folder (contract section 2)."""

import itertools
import os

# Domains 10..99 are this suite's; the ros2cli tests use their own range.
_DOMAINS = itertools.cycle(range(10 + os.getpid() % 40, 100))


def isolated_env(log_dir):
    """Environment for processes of their own: a domain no other test uses at the same time,
    local discovery, logs in ``log_dir``."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(next(_DOMAINS))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_LOG_DIR'] = str(log_dir)
    env['PYTHONUNBUFFERED'] = '1'
    return env
