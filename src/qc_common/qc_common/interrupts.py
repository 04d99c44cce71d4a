"""Ctrl-C from a program's first import on: never a traceback, never a wait for the start.

Python turns SIGINT into ``KeyboardInterrupt`` wherever the main thread happens to be: inside the
import of scipy (two seconds of a controller's start), or half way through the construction of an
rclpy executor, whose own clean-up then fails (``no attribute '_sigint_gc'``). So every
executable's entry point (``lazy_main``, in each package's ``executables.py``) takes SIGINT
before it imports anything heavy. While it imports the program's module nothing exists yet that
stopping would leave half done, so a Ctrl-C ends the process at once (exit 130). From then on
SIGINT is *held*: a Ctrl-C is only remembered, and the program acts on it at a point where
stopping is clean: a node checks ``pending`` before it builds itself and between callbacks for
its whole life (``qc_common.spin``); programs that compute long without spinning ``release`` it
once they are built, so that a Ctrl-C is a ``KeyboardInterrupt`` again.

Standard library only: importing this module must itself be quick.
"""

import importlib
import os
import signal

__all__ = ['EXIT_INTERRUPTED', 'hold', 'lazy_main', 'on_signal', 'pending', 'release']

EXIT_INTERRUPTED = 130
"""Exit status of a program stopped by Ctrl-C before it was up (128 + SIGINT, as a shell)."""

_state = {'held': False, 'pending': False}


def on_signal(signum, frame):
    """Signal handler: remembered while held, else ``KeyboardInterrupt`` (installed for SIGINT
    by ``hold``; programs that stop on SIGTERM the same way install it for SIGTERM too)."""
    if _state['held']:
        _state['pending'] = True
        return
    raise KeyboardInterrupt


def hold() -> None:
    """From now on a SIGINT is only remembered (``pending``) until ``release``. One the
    process was started ignoring (``node &`` in a script: a non-interactive shell ignores
    SIGINT for it) is taken too, as rclpy's own handler takes it, so that ``kill -INT`` stops
    a node however it was started."""
    signal.signal(signal.SIGINT, on_signal)
    _state['held'] = True


def pending() -> bool:
    """Whether a SIGINT came while held."""
    return _state['pending']


def release() -> None:
    """From now on a SIGINT raises ``KeyboardInterrupt`` again; one that came while held raises
    it now. Changes no signal disposition: rclpy's own handler, installed by ``rclpy.init``,
    calls this module's after it, so it must stay in place."""
    _state['held'] = False
    if _state['pending']:
        raise KeyboardInterrupt


def _end_now(signum, frame):
    """Signal handler while the entry module is imported: exit at once. Nothing is built or
    written yet, and ``os._exit`` runs none of the half-imported modules' clean-up, which a
    KeyboardInterrupt there might turn into noise."""
    os._exit(EXIT_INTERRUPTED)


def lazy_main(module_name: str, function: str = 'main'):
    """An entry point that imports ``module_name`` (a Ctrl-C meanwhile ends the program at once
    and quietly), then holds SIGINT and calls its ``function(argv)``."""
    def main(argv=None):
        signal.signal(signal.SIGINT, _end_now)  # taken even if the process was started ignoring it
        target = getattr(importlib.import_module(module_name), function)
        hold()
        return target(argv)
    main.__doc__ = f'Start ``{module_name}.{function}`` with SIGINT held (qc_common.interrupts).'
    return main
