"""A spin loop for lock-step nodes: hot-path subscriptions taken straight from one wait set.

The stock ``SingleThreadedExecutor`` rebuilds its wait set and walks generators for every
message, which caps a three-process lock-step loop at about a third of what the middleware can
carry (``shared/notes/middleware-speed.md``). ``LockstepSpinner`` waits on the node's entities
itself, takes the hot subscriptions' raw CDR bytes and calls their callbacks directly. Everything
else (parameter services, timers, clients) still goes through a regular executor, called only
when the wait set says one of those entities is ready, so ``ros2 param set`` and timers behave
exactly as in any rclpy node.

Hot subscriptions must be created with ``raw=True`` and ``callback_group=spinner.hot_group``;
the executor skips that group (it is marked busy while the executor runs), so each message is
taken by exactly one of the two paths.
"""

import os
import time

from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

__all__ = ['LockstepSpinner']


class LockstepSpinner:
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
        latency; it spends CPU, so only nodes on the critical path should poll.
    """

    OTHERS_PERIOD = 0.01
    """How often, at most, a busy loop stops to serve services and timers [s]."""

    def __init__(self, node, hot_group, poll_sec: float = 0.0):
        self.node = node
        self.hot_group = hot_group
        self.poll_sec = float(poll_sec)
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)
        self._context = node.context
        self._wait_set = None
        self._wait_set_size = None
        self._hot = []
        self._next_others = 0.0

    @staticmethod
    def make_hot_group():
        """A callback group for the hot subscriptions of one node."""
        return MutuallyExclusiveCallbackGroup()

    def _entities(self):
        hot, other_subs = [], []
        for sub in self.node.subscriptions:
            (hot if sub.callback_group is self.hot_group else other_subs).append(sub)
        self._hot = hot
        return hot, other_subs

    def _ensure_wait_set(self, n_subs, n_timers, n_clients, n_services):
        size = (n_subs, n_timers, n_clients, n_services)
        if size != self._wait_set_size:
            self._wait_set = _rclpy.WaitSet(n_subs, 0, n_timers, n_clients, n_services, 0,
                                            self._context.handle)
            self._wait_set_size = size
        return self._wait_set

    def _take_hot(self) -> int:
        """Take and handle every hot message already here, without waiting; return how many."""
        taken = 0
        for sub in self._hot:
            taken += self._drain(sub)
        return taken

    def spin_some(self, timeout_sec: float) -> None:
        """Handle what is ready, waiting up to timeout_sec for something to be.

        Raises
        ------
        ExternalShutdownException
            If the context was shut down (e.g. by SIGINT).
        """
        if not self._context.ok():
            raise ExternalShutdownException()
        if self._take_hot() or self._poll_hot():
            if time.monotonic() >= self._next_others:
                self._wait_and_serve(0.0, hot_too=False)
            return
        self._wait_and_serve(timeout_sec, hot_too=True)

    def _poll_hot(self) -> int:
        if self.poll_sec <= 0.0:
            return 0
        deadline = time.perf_counter() + self.poll_sec
        while time.perf_counter() < deadline:
            taken = self._take_hot()
            if taken:
                return taken
            os.sched_yield()  # let this process's DDS threads, or a peer, have the core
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
            for sub in hot:
                if sub.handle.pointer in ready_subs:
                    self._drain(sub)
        others = (len(wait_set.get_ready_entities('timer'))
                  + len(wait_set.get_ready_entities('client'))
                  + len(wait_set.get_ready_entities('service'))
                  + sum(1 for sub in other_subs if sub.handle.pointer in ready_subs))
        if others:
            self._serve_others(others)

    @staticmethod
    def _drain(sub) -> int:
        take, msg_type, callback = sub.handle.take_message, sub.msg_type, sub.callback
        with_info = sub._callback_type is Subscription.CallbackType.WithMessageInfo
        taken = 0
        while True:
            message = take(msg_type, True)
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

    def shutdown(self) -> None:
        """Release the executor (the node stays the caller's to destroy)."""
        self._executor.shutdown(timeout_sec=0)
