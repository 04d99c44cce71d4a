"""A process the tools start (``qc_client.processes.start_node``: the tuner's and the main job's
recorders, node sets) stops when the process that started it dies, even by SIGKILL, which runs
no clean-up: nothing is left behind recording or running."""

import os
import signal
import subprocess
import sys
import textwrap
import time

STARTER = textwrap.dedent('''
    import sys, time
    from qc_client.processes import start_node
    child = start_node('qc_plant', 'plant', ['--ros-args', '-p', 'autostart:=false'],
                       sys.argv[1])
    print(child.process.pid, flush=True)
    time.sleep(600)
''')


def gone(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return True
    return False


def wait_until(condition, timeout_sec: float) -> bool:
    deadline = time.monotonic() + timeout_sec
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.05)  # a poll of the condition, not a wait in its place
    return condition()


def test_a_started_node_stops_when_its_starter_is_killed(ros_env, tmp_path):
    log = tmp_path / 'plant.log'
    starter = subprocess.Popen([sys.executable, '-c', STARTER, str(log)], env=ros_env,
                               stdout=subprocess.PIPE, text=True, start_new_session=True)
    group = None
    try:
        group = int(starter.stdout.readline())  # the child leads its own process group
        assert wait_until(lambda: 'plant ready' in log.read_text(), 30.0), log.read_text()
        os.killpg(starter.pid, signal.SIGKILL)
        starter.wait(10)
        assert wait_until(lambda: gone(group), 20.0), 'the plant outlived its starter'
    finally:
        if starter.poll() is None:
            os.killpg(starter.pid, signal.SIGKILL)
        if group is not None and not gone(group):
            os.killpg(group, signal.SIGKILL)
