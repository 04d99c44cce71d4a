"""What ``record`` and ``replay`` share: their argument errors, message classes by type name,
and a start-up that turns SIGINT/SIGTERM into a stop request instead of an exception."""

import argparse
import importlib
import signal
import sys

__all__ = ['ArgumentParser', 'init_ros', 'message_class', 'shutdown_ros']


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are one line on stderr and exit status 2."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message}\n')


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Name``."""
    package, namespace, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def init_ros(prog: str, argv):
    """Apply the project's environment defaults and ``rclpy.init`` without rclpy's signal
    handlers; return a list that SIGINT or SIGTERM append to (the caller stops when it is not
    empty), or None after printing one line if the environment or arguments are bad."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from qc_common.node_main import check_environment
    from qc_common.rclpy_private import RCLError

    error = check_environment()
    if error:
        print(f'{prog}: error: {error}', file=sys.stderr)
        return None
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as exc:
        print(f'{prog}: error: bad arguments: {exc}'.splitlines()[0], file=sys.stderr)
        return None
    stop = []

    def on_signal(signum, frame):
        stop.append(signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return stop


def shutdown_ros(node=None, spinner=None):
    """Undo ``init_ros``: ignore further signals, release the spinner and node, shut down."""
    import rclpy

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    if spinner is not None:
        spinner.shutdown()
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()
