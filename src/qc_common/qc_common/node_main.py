"""The ``main()`` every node executable shares: safe environment, init, spin, clean shutdown."""

import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
import rclpy.logging

from qc_common import interrupts
from qc_common.overrides import check_declared
from qc_common.spin import make_hot_group, spinner_for
from qc_common.startup import BadInput, entry_point, init_rclpy
from qc_common.usage import help_requested, print_usage

__all__ = ['CRITICAL_PATH_POLL_SEC', 'check_environment', 'closing_logger', 'fastdds_profile',
           'ignore_further_interrupts', 'init_signals', 'program_name',
           'quiet_half_built_executors', 'run_node', 'stopped_by_signal']

_MAX_DOMAIN_ID = 232  # the largest domain id Fast DDS's port mapping allows

CRITICAL_PATH_POLL_SEC = 0.0005
"""How long the plant and controller poll for the other's answer before blocking [s]."""


def fastdds_profile() -> str:
    """Path of the project's Fast DDS profile (prompt repair of lost reliable samples)."""
    from ament_index_python.packages import get_package_share_directory

    return os.path.join(get_package_share_directory('qc_common'), 'config', 'fastdds.xml')


def check_environment(environ=os.environ) -> str:
    """Apply the project's safe defaults; return '' or a one-line error about the environment.

    Discovery stays on this host unless the user chose otherwise (contract section 2), and Fast
    DDS uses the project's profile unless the user named another.
    """
    environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') == 'rmw_fastrtps_cpp':
        environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', fastdds_profile())
    domain = environ.get('ROS_DOMAIN_ID', '').strip()
    if domain:
        # isdigit() also takes digits int() refuses ('²') or reads ('٣'): ASCII only
        if not (domain.isascii() and domain.isdigit()) or int(domain) > _MAX_DOMAIN_ID:
            return (f'ROS_DOMAIN_ID={domain!r} is not allowed: use a whole number from 0 to '
                    f'{_MAX_DOMAIN_ID}')
    return ''


def program_name() -> str:
    """The running executable's name, as errors name it (``plant``, ``tuner``...)."""
    return os.path.basename(sys.argv[0]) or 'node'


def init_signals(args) -> None:
    """``rclpy.init`` without rclpy's signal handlers: SIGINT and SIGTERM are this program's
    (``qc_common.interrupts.on_signal``: held while it starts; a node holds them for life and
    its spinner stops between callbacks, the tuner releases them: a KeyboardInterrupt). rclpy's
    own would shut the context down the moment a signal came, and every log line after that
    (the node's "ready" while it is still being built, what it says as it closes) would print
    "Failed to publish log message to rosout" besides. The spinners wait 50 ms at most, so the
    interrupt is taken as quickly."""
    from rclpy.signals import SignalHandlerOptions

    signal.signal(signal.SIGTERM, interrupts.on_signal)  # as rclpy's, even if ignored at start
    init_rclpy(args, signal_handler_options=SignalHandlerOptions.NO)


def stopped_by_signal() -> bool:
    """Whether a Ctrl-C came while SIGINT was held, or a signal shut down the rclpy context
    this program initialised: what then fails (a publisher's context is invalid) is no error."""
    return interrupts.pending() or not rclpy.ok()


def closing_logger(node):
    """The logger for what ``node`` says while it closes: its own, or, once a signal has shut
    the context down (Ctrl-C, SIGTERM), ``<its name>.closing``, which does not publish to
    ``/rosout``: the node's rosout publisher went with the context, and a log line through it
    prints "Failed to publish log message to rosout" besides."""
    logger = node.get_logger()
    if node.context.ok():
        return logger
    return rclpy.logging.get_logger(f'{logger.name}.closing')


def quiet_half_built_executors() -> None:
    """rclpy's ``Executor.__del__`` reads ``_sigint_gc``, which ``__init__`` sets only after it
    has made its guard conditions: an executor whose construction failed because a signal shut
    the context down meanwhile prints an AttributeError when it is collected. From now on that
    one, after a signal, is no error; anything else is shown as Python shows it."""
    sys.unraisablehook = _quiet_half_built_executor


def _quiet_half_built_executor(unraisable, previous=sys.unraisablehook):
    if not (stopped_by_signal() and isinstance(unraisable.exc_value, AttributeError)
            and '_sigint_gc' in str(unraisable.exc_value)):
        previous(unraisable)


def ignore_further_interrupts() -> None:
    """From now on SIGINT and SIGTERM are ignored: once shutdown has begun, a second Ctrl-C
    (``ros2 launch`` sends its own after the terminal's) or a SIGTERM after it must not break
    the clean-up with a KeyboardInterrupt traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def run_node(node_class, args=None, poll_sec: float = 0.0, declare=None) -> int:
    """Construct ``node_class(hot_group)`` and spin it (``spinner_for``) until shutdown.

    With ``-h`` or ``--help`` among the program's own arguments it prints the usage, the first
    paragraph of the node's module docstring and the parameters ``declare(node)`` declares
    (``qc_common.usage``) and exits 0 at once, starting nothing.

    A node with ``next_alarm()`` and ``on_alarm()`` methods is its spinner's alarm (see
    ``qc_common.spin``).

    ``poll_sec`` is how long the spinner polls before blocking (see LockstepSpinner): nodes on
    the lock-step loop's critical path (plant, controller) poll.

    Bad ROS arguments or parameter files, and a bad parameter override (out of range, wrong
    type, refused by the node's checks), exit with status 2 and one line on stderr, not a
    traceback (``qc_common.startup``).

    Ctrl-C and SIGTERM at any moment stop it quietly: both stay held (``qc_common.interrupts``)
    for the node's whole life, one that came before the node is built stops it there (exit
    130), the spinner stops between two callbacks once one came, and what fails because a
    signal came while the node was being built is not an error.
    """
    if declare is not None and help_requested(args):
        return print_usage(node_class.__module__.split('.')[0], program_name(),
                           sys.modules[node_class.__module__].__doc__ or '', declare)
    return entry_point(program_name(), hold=True)(_run_node)(node_class, args, poll_sec,
                                                               declare)


def _run_node(node_class, args, poll_sec, declare=None):
    error = check_environment()
    if error:
        raise BadInput(error)
    init_signals(args)  # rcl checks the ROS arguments' form
    if declare is not None:  # the executable is named as its node
        check_declared(sys.argv if args is None else args, program_name(), declare,
                       f'ros2 run {node_class.__module__.split(".")[0]} {program_name()} --help')
    node = None
    spinner = None
    try:
        if interrupts.pending():  # Ctrl-C while rcl read the arguments: stop before building
            return interrupts.EXIT_INTERRUPTED
        hot_group = make_hot_group()
        try:
            node = node_class(hot_group)
        except ValueError as exc:
            raise BadInput(f'bad parameter: {exc}') from None

        alarm = node if callable(getattr(node, 'next_alarm', None)) else None
        if stopped_by_signal():  # an executor cannot be built on a context shut down
            return 0
        quiet_half_built_executors()
        spinner = spinner_for(node, hot_group, poll_sec, alarm)
        spinner.spin()  # SIGINT and SIGTERM stay held: the spinner stops between callbacks
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if not stopped_by_signal():
            raise
    finally:
        ignore_further_interrupts()
        if spinner is not None:
            spinner.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
