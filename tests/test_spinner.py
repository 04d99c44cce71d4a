"""The spinners: the private rclpy names the fast one needs exist here, the public fallback does
the same work, and both wait for an alarm without blocking messages."""

import json
import os
import subprocess
import sys
import time
import types

import pytest
from std_msgs.msg import String

from qc_common import rclpy_private
from qc_common.qos import EPISODE_QOS
from qc_common.spin import ExecutorSpinner, LockstepSpinner, make_hot_group, spinner_for


def test_the_private_rclpy_names_exist_in_the_installed_rclpy():
    assert rclpy_private.missing_names() == []


def test_a_missing_private_name_is_named():
    wait_set = types.SimpleNamespace(**{name: None for name in rclpy_private.REQUIRED['WaitSet']
                                        if name != 'wait'})
    fake = types.SimpleNamespace(WaitSet=wait_set, RCLError=RuntimeError)
    assert rclpy_private.missing_names(fake) == ['WaitSet.wait', 'Subscription']


def test_callbacks_with_and_without_message_info_are_told_apart():
    assert not rclpy_private.callback_takes_message_info(lambda msg: None)
    assert rclpy_private.callback_takes_message_info(lambda msg, info: None)


@pytest.fixture
def context_node(ros_env):
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('spinner_test', context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


class Alarm:
    def __init__(self, due):
        self.due, self.fired_at = due, None

    def next_alarm(self):
        return self.due if self.fired_at is None else None

    def on_alarm(self):
        self.fired_at = time.monotonic()


SPINNERS = {'lockstep': lambda node, group, alarm: LockstepSpinner(node, group, alarm=alarm),
            'events': lambda node, group, alarm: ExecutorSpinner(node, group, alarm=alarm),
            'single': lambda node, group, alarm: ExecutorSpinner(node, group, alarm=alarm,
                                                                 message_info=True)}


@pytest.mark.parametrize('kind', SPINNERS)
def test_every_spinner_takes_raw_messages_and_fires_the_alarm_on_time(context_node, kind):
    node = context_node
    hot_group = make_hot_group()
    alarm = Alarm(time.monotonic() + 0.3)
    spinner = SPINNERS[kind](node, hot_group, alarm)
    received, with_info = [], []
    pub = node.create_publisher(String, 'spin_test', EPISODE_QOS)
    node.create_subscription(String, 'spin_test', received.append, EPISODE_QOS,
                             callback_group=hot_group, raw=True)
    if kind != 'events':  # Jazzy's EventsExecutor cannot call these
        node.create_subscription(String, 'spin_test', lambda m, info: with_info.append(info),
                                 EPISODE_QOS, callback_group=hot_group, raw=True)
    subscriptions = 1 if kind == 'events' else 2
    try:
        assert spinner.spin_until(lambda: pub.get_subscription_count() >= subscriptions, 10.0)
        pub.publish(String(data='hello'))
        assert spinner.spin_until(lambda: received and (kind == 'events' or with_info), 10.0)
        assert isinstance(received[0], bytes) and b'hello' in received[0]
        assert kind == 'events' or 'source_timestamp' in with_info[0]
        if alarm.fired_at is None:  # messages are taken while the alarm is pending
            assert spinner.spin_until(lambda: alarm.fired_at is not None, 5.0)
        assert alarm.due <= alarm.fired_at < alarm.due + 0.1
    finally:
        spinner.shutdown()


def test_spinner_for_picks_the_fast_spinner_here(context_node):
    spinner = spinner_for(context_node, make_hot_group())
    try:
        assert isinstance(spinner, LockstepSpinner)
    finally:
        spinner.shutdown()


@pytest.mark.parametrize('kind', ['lockstep', 'events'])
def test_a_subscription_destroyed_between_spins_is_left_alone(context_node, kind):
    node = context_node
    hot_group = make_hot_group()
    spinner = SPINNERS[kind](node, hot_group, None)
    received = []
    pub = node.create_publisher(String, 'spin_gone', EPISODE_QOS)
    sub = node.create_subscription(String, 'spin_gone', received.append, EPISODE_QOS,
                                   callback_group=hot_group, raw=True)
    kept = []
    node.create_subscription(String, 'spin_gone', kept.append, EPISODE_QOS,
                             callback_group=hot_group, raw=True)
    try:
        assert spinner.spin_until(lambda: pub.get_subscription_count() >= 2, 10.0)
        pub.publish(String(data='one'))
        assert spinner.spin_until(lambda: received and kept, 10.0)
        node.destroy_subscription(sub)
        pub.publish(String(data='two'))
        assert spinner.spin_until(lambda: len(kept) == 2, 10.0)
        assert len(received) == 1
    finally:
        spinner.shutdown()


def test_a_polling_spinner_leaves_its_process_one_blas_thread(ros_env):
    """In a fresh process (where OpenBLAS starts with a thread per core), building a polling
    spinner leaves numpy's and scipy's BLAS at one thread, as OpenBLAS itself reports."""
    child = (
        'import ctypes, json, numpy, scipy.linalg, rclpy\n'
        'from qc_common.spin import LockstepSpinner, make_hot_group\n'
        'paths = {l.split()[-1] for l in open("/proc/self/maps") if "openblas" in l.lower()}\n'
        'getters = []\n'
        'for path in sorted(paths):\n'
        '    lib = ctypes.CDLL(path)\n'
        '    getters += [getattr(lib, n) for n in ("openblas_get_num_threads",\n'
        '                "scipy_openblas_get_num_threads", "scipy_openblas_get_num_threads64_")\n'
        '                if hasattr(lib, n)][:1]\n'
        'before = [get() for get in getters]\n'
        'rclpy.init(); node = rclpy.create_node("blas_probe")\n'
        'LockstepSpinner(node, make_hot_group(), poll_sec=1e-4)\n'
        'print(json.dumps([before, [get() for get in getters]]))\n')
    env = {k: v for k, v in ros_env.items()
           if k not in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS')}
    out = subprocess.run([sys.executable, '-c', child], env=env, capture_output=True, text=True,
                         timeout=60, check=True).stdout
    before, after = json.loads(out.strip().splitlines()[-1])
    assert after and after == [1] * len(after), out
    if len(os.sched_getaffinity(0)) > 1:
        assert max(before) > 1, f'OpenBLAS began single-threaded: this test proves nothing: {out}'
