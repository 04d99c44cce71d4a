"""What ``record`` and ``replay`` share: their argument errors, message classes by type name,
and a start-up that turns SIGINT/SIGTERM into a stop request instead of an exception."""

import importlib
import signal

from qc_common.startup import ArgumentParser, BadInput, init_rclpy

__all__ = ['ArgumentParser', 'init_ros', 'message_class', 'shutdown_ros']


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Name``."""
    package, namespace, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{namespace}'), name)


def init_ros(argv):
    """Apply the project's environment defaults and ``rclpy.init`` without rclpy's signal
    handlers; return a list that SIGINT or SIGTERM append to (the caller stops when it is not
    empty). A bad environment or bad ROS arguments raise BadInput."""
    from rclpy.signals import SignalHandlerOptions

    from qc_common.node_main import check_environment

    error = check_environment()
    if error:
        raise BadInput(error)
    init_rclpy(argv, signal_handler_options=SignalHandlerOptions.NO)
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
