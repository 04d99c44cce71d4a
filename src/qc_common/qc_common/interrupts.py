"""Ctrl-C from a program's first import on: held while it starts, never a traceback.

Python turns SIGINT into ``KeyboardInterrupt`` wherever the main thread happens to be: inside the
import of scipy (two seconds of a controller's start), or half way through the construction of an
rclpy executor, whose own clean-up then fails (``no attribute '_sigint_gc'``). So every
executable's entry point (``lazy_main``, in each package's ``executables.py``) *holds* SIGINT
before it imports anything heavy: a Ctrl-C is only remembered, and the program acts on it at a
point where stopping is clean: a node checks ``pending`` between callbacks for its whole life
(``qc_common.spin``); programs that compute long without spinning ``release`` it once they are
built, so that a Ctrl-C is a ``KeyboardInterrupt`` again.

Standard library only: importing this module must itself be quick.
"""

import importlib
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


def lazy_main(module_name: str, function: str = 'main'):
    """An entry point that holds SIGINT, then imports ``module_name`` and calls its
    ``function(argv)``; a Ctrl-C during the import ends the program quietly."""
    def main(argv=None):
        hold()
        target = getattr(importlib.import_module(module_name), function)
        if pending():
            return EXIT_INTERRUPTED
        return target(argv)
    main.__doc__ = f'Start ``{module_name}.{function}`` with SIGINT held (qc_common.interrupts).'
    return main
