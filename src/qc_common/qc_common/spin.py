"""A spin loop for lock-step nodes: hot-path subscriptions taken straight from one wait set.

The stock ``SingleThreadedExecutor`` rebuilds its wait set and walks generators for every
message, which caps a three-process lock-step loop at about a third of what the middleware can
carry (docs/performance.md). ``LockstepSpinner`` waits on the node's entities
itself, takes the hot subscriptions' raw CDR bytes and calls their callbacks directly. Everything
else (parameter services, timers, clients) still goes through a regular executor, called only
when the wait set says one of those entities is ready, so ``ros2 param set`` and timers behave
exactly as in any rclpy node.

Hot subscriptions must be created with ``raw=True`` and ``callback_group=spinner.hot_group``;
the executor skips that group (it is marked busy while the executor runs), so each message is
taken by exactly one of the two paths.

The private rclpy names this needs live in ``qc_common.rclpy_private``; ``spinner_for`` checks
them and, where this rclpy lacks one, spins with the public ``EventsExecutor`` instead.

A node that must act at a given wall time (the plant's real-time pacing) passes an ``alarm``:
an object with ``next_alarm()`` (a ``time.monotonic()`` time, or None) and ``on_alarm()``. The
spinner waits for it in its wait set, so services and messages are served meanwhile; no
callback ever sleeps.
"""

import logging
import os
import time
import weakref

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from qc_common import interrupts, rclpy_private

__all__ = ['ExecutorSpinner', 'LockstepSpinner', 'make_hot_group', 'single_threaded_blas',
           'spinner_for']


def make_hot_group():
    """A callback group for the hot subscriptions of one node."""
    return MutuallyExclusiveCallbackGroup()


def spinner_for(node, hot_group, poll_sec: float = 0.0, alarm=None, message_info=False):
    """The fastest spinner this rclpy allows: a LockstepSpinner, or an ExecutorSpinner (with a
    logged warning naming what is missing) where rclpy lacks a private name it needs.
    ``message_info``: some hot callback takes ``(message, message_info)`` (see
    ExecutorSpinner)."""
    missing = rclpy_private.missing_names()
    if missing:
        spinner = ExecutorSpinner(node, hot_group, poll_sec, alarm, message_info)
        logging.getLogger('qc_common.spin').warning(
            'this rclpy lacks %s; spinning with rclpy %s (slower)', ', '.join(missing),
            type(spinner.executor).__name__)
        return spinner
    return LockstepSpinner(node, hot_group, poll_sec, alarm)


def single_threaded_blas() -> int:
    """Make every BLAS this process has loaded (numpy's, scipy's OpenBLAS) compute in the
    calling thread only; return how many libraries that was.

    Spinners of nodes on the loop's critical path call it. After a call it spreads over threads
    (the plant's ``expm`` of its model at each episode start, an LQR design), OpenBLAS leaves
    its worker thread spinning, measured here at 70-100 ms of a core per episode start: on the
    two cores the plant and the controller both need, the next episode's first 100-200 steps
    ran at half speed (episodes of 150 steps back to back: 0.42 of a long episode's rate; 1.0
    with one thread). Their matrices are at most 9 x 9, too small to gain from threads, and the
    results are the same bits either way.
    """
    from threadpoolctl import threadpool_info, threadpool_limits

    threadpool_limits(limits=1, user_api='blas')  # applies at once, for the process's life
    return sum(1 for library in threadpool_info() if library['user_api'] == 'blas')


class _Spinner:
    """What both spinners share: ``spin``, ``spin_until`` and the alarm."""

    def __init__(self, node, hot_group, alarm):
        self.node = node
        self.hot_group = hot_group
        self._alarm = alarm
        self._context = node.context

    def _check_stop(self):
        """Raise what stops the spinning: a shut-down context, or a signal a node holds.

        A node keeps SIGINT and SIGTERM held while it runs (``qc_common.interrupts``) and stops
        here, between callbacks: a KeyboardInterrupt raised by the signal handler could land
        anywhere, e.g. in an rclpy ``__del__``, where Python swallows it and the node runs on.
        """
        if interrupts.pending():
            raise KeyboardInterrupt
        if not self._context.ok():
            raise ExternalShutdownException()

    def _alarm_wait(self, timeout_sec):
        """Fire the alarm if it is due and return None; else the time to wait at most [s]."""
        due = self._alarm.next_alarm() if self._alarm is not None else None
        if due is None:
            return timeout_sec
        left = due - time.monotonic()
        if left <= 0.0:
            self._alarm.on_alarm()
            return None
        return min(timeout_sec, left)

    def spin(self) -> None:
        """Spin until the context is shut down."""
        while True:
            self.spin_some(0.05)

    def spin_until(self, done, timeout_sec: float) -> bool:
        """Spin until ``done()`` is true or timeout_sec passes; return ``done()``."""
        deadline = time.monotonic() + timeout_sec
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                return bool(done())
            self.spin_some(min(left, 0.05))
        return True


class ExecutorSpinner(_Spinner):
    """Spin one node with a public rclpy executor (the fallback of ``spinner_for``): the same
    interface as LockstepSpinner, without its fast path.

    The executor is ``rclpy.experimental.EventsExecutor``, the fastest public one here, unless
    ``message_info``: Jazzy's EventsExecutor fails (``SystemError``) on a callback that takes
    the message info, so such a node (the recorder) gets the SingleThreadedExecutor.
    ``poll_sec`` is accepted for the same signature; an executor does not poll.
    """

    def __init__(self, node, hot_group, poll_sec: float = 0.0, alarm=None, message_info=False):
        from rclpy.experimental import EventsExecutor

        super().__init__(node, hot_group, alarm)
        if poll_sec > 0.0:  # a node on the loop's critical path (see LockstepSpinner)
            single_threaded_blas()
        kind = SingleThreadedExecutor if message_info else EventsExecutor
        self.executor = kind(context=node.context)
        self.executor.add_node(node)

    def spin_some(self, timeout_sec: float) -> None:
        """Handle what is ready, waiting up to timeout_sec for something to be."""
        self._check_stop()
        timeout_sec = self._alarm_wait(timeout_sec)
        if timeout_sec is not None:
            self.executor.spin_once(timeout_sec=timeout_sec)

    def shutdown(self) -> None:
        """Release the executor (the node stays the caller's to destroy)."""
        self.executor.shutdown()


class LockstepSpinner(_Spinner):
    """Spin one node; fast path for its ``hot_group`` subscriptions.

    Parameters
    ----------
    node : rclpy.node.Node
        The node to spin. Create its hot subscriptions with ``callback_group=hot_group``.
    hot_group : rclpy.callback_groups.CallbackGroup
        The group whose subscriptions take the fast path (see ``make_hot_group``).
    poll_sec : float
        How long to poll the hot subscriptions before blocking in a wait [s]. A blocking
        ``rcl_wait`` costs about 0.1 ms on this kind of machine even when it returns at once,
        about what a lock-step peer takes to answer, so polling first halves the loop's
        latency; it spends CPU, so only nodes on the critical path should poll. Such a node's
        BLAS is made single-threaded (``single_threaded_blas``).
    """

    OTHERS_PERIOD = 0.01
    """How often, at most, a busy loop stops to serve services and timers [s]."""

    def __init__(self, node, hot_group, poll_sec: float = 0.0, alarm=None):
        super().__init__(node, hot_group, alarm)
        self.poll_sec = float(poll_sec)
        if self.poll_sec > 0.0:  # a node on the loop's critical path
            single_threaded_blas()
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)
        self._wait_set = None
        self._wait_set_size = None
        self._hot = []
        # per hot subscription, what taking and handling its messages needs, looked up once
        # per refresh of the node's entities, not per message: (take, type, callback, info)
        self._takers = ()
        # subscription -> whether its callback takes the message info
        self._with_info = weakref.WeakKeyDictionary()
        self._next_others = 0.0

    def _entities(self):
        hot, other_subs = [], []
        for sub in self.node.subscriptions:
            (hot if sub.callback_group is self.hot_group else other_subs).append(sub)
        self._hot = hot
        takers = []
        for sub in hot:
            with_info = self._with_info.get(sub)
            if with_info is None:
                with_info = self._with_info[sub] = rclpy_private.callback_takes_message_info(
                    sub.callback)
            takers.append((sub.handle.take_message, sub.msg_type, sub.callback, with_info))
        self._takers = tuple(takers)
        return hot, other_subs

    def _ensure_wait_set(self, n_subs, n_timers, n_clients, n_services):
        size = (n_subs, n_timers, n_clients, n_services)
        if size != self._wait_set_size:
            self._wait_set = rclpy_private.wait_set(n_subs, n_timers, n_clients, n_services,
                                                    self._context)
            self._wait_set_size = size
        return self._wait_set

    def _take_hot(self) -> int:
        """Take and handle every hot message already here, without waiting; return how many."""
        taken = 0
        for taker in self._takers:
            taken += self._drain(*taker)
        return taken

    def spin_some(self, timeout_sec: float) -> None:
        """Handle what is ready, waiting up to timeout_sec for something to be.

        Raises
        ------
        KeyboardInterrupt
            If a SIGINT or SIGTERM came while held (``qc_common.interrupts``).
        ExternalShutdownException
            If the context was shut down.
        """
        self._check_stop()
        timeout_sec = self._alarm_wait(timeout_sec)
        if timeout_sec is None:
            return
        if self._take_hot() or self._poll_hot():
            if time.monotonic() >= self._next_others:
                self._wait_and_serve(0.0, hot_too=False)
            return
        self._wait_and_serve(timeout_sec, hot_too=True)

    def _poll_hot(self) -> int:
        if self.poll_sec <= 0.0:
            return 0
        clock, take_hot, sched_yield = time.perf_counter, self._take_hot, os.sched_yield
        deadline = clock() + self.poll_sec
        while clock() < deadline:
            taken = take_hot()
            if taken:
                return taken
            sched_yield()  # let this process's DDS threads, or a peer, have the core
        return 0

    def _wait_and_serve(self, timeout_sec, hot_too):
        hot, other_subs = self._entities()
        node = self.node
        timers, clients, services = list(node.timers), list(node.clients), list(node.services)
        wait_set = self._ensure_wait_set(len(hot) + len(other_subs), len(timers), len(clients),
                                         len(services))
        wait_set.clear_entities()
        for sub in hot if hot_too else ():
            wait_set.add_subscription(sub.handle)
        for sub in other_subs:
            wait_set.add_subscription(sub.handle)
        for timer in timers:
            wait_set.add_timer(timer.handle)
        for client in clients:
            wait_set.add_client(client.handle)
        for service in services:
            wait_set.add_service(service.handle)
        wait_set.wait(max(0, int(timeout_sec * 1e9)))
        self._next_others = time.monotonic() + self.OTHERS_PERIOD

        ready_subs = wait_set.get_ready_entities('subscription')
        if hot_too:
            for sub, taker in zip(hot, self._takers):
                if sub.handle.pointer in ready_subs:
                    self._drain(*taker)
        others = (len(wait_set.get_ready_entities('timer'))
                  + len(wait_set.get_ready_entities('client'))
                  + len(wait_set.get_ready_entities('service'))
                  + sum(1 for sub in other_subs if sub.handle.pointer in ready_subs))
        if others:
            self._serve_others(others)

    def _drain(self, take, msg_type, callback, with_info) -> int:
        taken = 0
        while True:
            try:
                message = take(msg_type, True)
            except rclpy_private.RCLError:  # destroyed since the last look at the node
                self._entities()
                return taken
            if message is None:
                return taken
            if with_info:  # (data, MessageInfo), as rclpy's executor calls such callbacks
                callback(*message)
            else:
                callback(message[0])
            taken += 1

    def _serve_others(self, count):
        # Mark the hot group busy so the executor's wait set leaves its subscriptions out.
        hot = self._hot
        if hot and not self.hot_group.beginning_execution(hot[0]):
            return
        try:
            for _ in range(count):
                self._executor.spin_once(timeout_sec=0)
        finally:
            if hot:
                self.hot_group.ending_execution(hot[0])

    def shutdown(self) -> None:
        """Release the executor (the node stays the caller's to destroy)."""
        self._executor.shutdown(timeout_sec=0)
