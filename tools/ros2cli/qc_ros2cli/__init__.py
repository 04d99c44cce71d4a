"""A ``ros2`` command for pip-only machines (ROS 2 Jazzy from PyPI wheels, no ros2cli).

It provides the verbs ROS users type daily -- ``run``, ``param
describe|get|set|list|dump|load|delete``, ``topic list|info|type|find|echo|hz|bw|pub``, ``node
list|info``, ``service list|type|call``, ``interface list|show``, ``pkg
list|executables|prefix`` and ``bag record|play|info`` -- with the syntax, output, streams and
exit statuses of ros2cli 0.32 (Jazzy).
"""


def main(argv=None):
    """Entry point of ``ros2``. A Ctrl-C while the command's code is still being imported is
    held and ends the command quietly (exit 2, ros2cli's status for SIGINT) once the import is
    done; from ``qc_ros2cli.main.main`` on, KeyboardInterrupt is caught there."""
    import signal

    held = []
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    from qc_ros2cli.main import main as run_command

    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if held:
        return int(signal.SIGINT)
    return run_command(argv)
