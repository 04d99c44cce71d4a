"""The one start-up path of every executable: bad input ends in one line and exit code 2.

Every ``main`` of the workspace (the nodes, the tuner, record, replay, report, sil, study) is
wrapped in ``entry_point``; what the user got wrong is raised as ``BadInput`` (or is one of the
rclpy and argparse errors below) and is printed as ``PROGRAM: error: WHAT`` on stderr, with exit
code 2 and never a traceback:

- malformed ``--ros-args`` and an unreadable ``--params-file``, or one rcl would take long
  over (too large, too deep, too many entries: ``check_params_files``, before rcl reads it;
  ``init_rclpy``, ``ros_arguments``);
- a parameter override of the wrong type or out of range (rclpy's ``ParameterException``);
- a bad command-line option (``ArgumentParser``: one line, not the usage block);
- a file the program would write that exists, is a directory, or cannot be created
  (``check_output``), checked before any work starts.
"""

import argparse
import functools
import os
import re
import stat
import sys
import tempfile
import warnings

__all__ = ['ArgumentParser', 'BadInput', 'MAX_PARAMS_DEPTH', 'MAX_PARAMS_ENTRIES',
           'MAX_PARAMS_FILE_BYTES', 'check_output', 'check_params_files', 'entry_point',
           'finite_option', 'init_rclpy', 'input_file_problem', 'int_option',
           'params_shape_problem', 'ros_arguments']

EXIT_BAD_INPUT = 2


class BadInput(Exception):
    """Input the user gave cannot be used; the message names the value and what is allowed."""


def _one_line(text) -> str:
    """The first line of an error, without the rcl source location (``, at /path/file.c:12``)
    and rcl's filler (``Error: error not set``)."""
    line = str(text).strip().splitlines()[0] if str(text).strip() else 'unknown error'
    line = re.sub(r',? at /\S+:\d+', '', line)
    line = line.replace(' Error: error not set', '').strip()
    return line.rstrip('.,')


def entry_point(program: str, hold: bool = False):
    """Decorate ``main(argv=None) -> int``: bad input (``BadInput``, rclpy's parameter and
    argument errors) exits 2 with one line naming it, never a traceback.

    A Ctrl-C held since the program's first import (``qc_common.interrupts``) stops it quietly
    here (exit 130), and from here on Ctrl-C is a ``KeyboardInterrupt`` again; with ``hold``,
    SIGINT stays held and ``main`` releases it itself once it is ready to be stopped.
    """
    def decorate(main):
        @functools.wraps(main)
        def wrapped(*args, **kwargs):
            from rclpy.exceptions import ParameterException

            from qc_common import interrupts
            from qc_common.rclpy_private import RCLError

            try:
                if not hold:
                    interrupts.release()
                return main(*args, **kwargs)
            except KeyboardInterrupt:
                return interrupts.EXIT_INTERRUPTED
            except BadInput as exc:
                reason = _one_line(exc)
            except ParameterException as exc:
                reason = f'bad parameter: {_one_line(exc)}'
            except RCLError as exc:  # from rclpy.init or remove_ros_args: the ROS arguments
                reason = f'bad ROS arguments: {_one_line(exc)}'
            print(f'{program}: error: {reason}', file=sys.stderr)
            return EXIT_BAD_INPUT
        return wrapped
    return decorate


def _parsing_ros_arguments(call):
    """``call()``, which parses ROS arguments; their errors raise BadInput. rcl also logs such
    an error on stderr itself (``[ERROR] [rcl]: Failed to parse global arguments``): what the
    call writes there is kept back and shown only if the call succeeds, so that a bad argument
    is still one line."""
    from qc_common.rclpy_private import RCLError

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            result = call()
        except RCLError as exc:
            raise BadInput(f'bad ROS arguments: {_one_line(exc)}') from None
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        os.write(2, held.read())
    return result


MAX_PARAMS_FILE_BYTES = 256 * 2 ** 10
"""Largest ``--params-file`` read: a parameter file is a few kilobytes (the project's largest,
the tuner's, 2.3 KB). Bounds the time of what reads one as a whole besides rcl (the check of
its names against the node's, ``qc_common.overrides``: PyYAML, a second of CPU a megabyte)."""

MAX_PARAMS_DEPTH = 32
"""Deepest nesting of maps and lists a ``--params-file`` may have: a node's parameters are a
handful of levels deep (``/**/tuner: ros__parameters: road: seed:``). rcl's parse takes time
quadratic in the depth: 100 000 levels, 500 KB, hold a node's start for a minute and a half."""

MAX_PARAMS_ENTRIES = 4096
"""Most keys, values (maps and lists among them) and list items a ``--params-file`` may hold
(the tuner's holds 134). rcl's parse takes time quadratic in the number of parameters and
in the length of a list of numbers: 340 000 integers take it minutes, 4096 20 ms."""


def input_file_problem(path: str, max_bytes: int = None, folder_allowed=False) -> str:
    """'' if ``path`` is a file a program may read: a regular file (or, ``folder_allowed``, a
    folder) of at most ``max_bytes``; else what it is, to follow its name in an error (``is not
    a regular file ...``, ``is N bytes; at most M are read``, the reason it cannot be looked
    at). Reading a FIFO or a device would never end, nor would one of /dev/zero's size."""
    try:
        status = os.stat(path)
    except OSError as exc:
        return f'cannot be read: {exc.strerror}'
    if stat.S_ISDIR(status.st_mode) and folder_allowed:
        return ''
    if not stat.S_ISREG(status.st_mode):
        what = 'a folder' if stat.S_ISDIR(status.st_mode) else 'not a regular file'
        return f'is {what} (a FIFO or a device is never read)'
    if max_bytes is not None and status.st_size > max_bytes:
        return f'is {status.st_size} bytes; at most {max_bytes} are read'
    return ''


def params_shape_problem(path: str) -> str:
    """'' if the YAML in ``path`` nests at most ``MAX_PARAMS_DEPTH`` levels and holds at most
    ``MAX_PARAMS_ENTRIES`` entries; else which bound it passes, to follow its name in an error.

    Read from yaml's event stream (libyaml's, the parser rcl uses, where PyYAML has it): that
    takes time linear in what it reads, holds no tree, and stops at the first entry past a
    bound, so a file rcl would take minutes over is refused in milliseconds."""
    import yaml

    try:
        with open(path, 'rb') as stream:
            return _shape_problem(
                yaml.parse(stream, Loader=getattr(yaml, 'CSafeLoader', yaml.SafeLoader)))
    except (OSError, yaml.YAMLError):
        return ''  # not YAML (as far as it was read): rcl says what is wrong with it


def _shape_problem(events) -> str:
    from yaml import CollectionEndEvent, CollectionStartEvent, NodeEvent

    depth = entries = 0
    for event in events:
        depth += isinstance(event, CollectionStartEvent) - isinstance(event, CollectionEndEvent)
        entries += isinstance(event, NodeEvent)  # a scalar, alias, map or list
        if depth > MAX_PARAMS_DEPTH:
            return (f'nests maps and lists more than {MAX_PARAMS_DEPTH} levels deep; at most '
                    f'{MAX_PARAMS_DEPTH} are read')
        if entries > MAX_PARAMS_ENTRIES:
            return (f'holds more than {MAX_PARAMS_ENTRIES} keys, values and list items; at most '
                    f'{MAX_PARAMS_ENTRIES} are read')
    return ''


def check_params_files(argv) -> None:
    """Raise BadInput for a ``--params-file`` that rcl would read forever or at length, before
    rcl reads it: a FIFO, a device, a folder, a file above ``MAX_PARAMS_FILE_BYTES``, or one
    nested too deep or holding too much (``params_shape_problem``). rcl reports a missing or
    malformed one itself."""
    argv = list(argv)
    for flag, path in zip(argv, argv[1:]):
        if flag != '--params-file' or not os.path.exists(path):
            continue
        problem = input_file_problem(path, MAX_PARAMS_FILE_BYTES) or params_shape_problem(path)
        if problem:
            raise BadInput(f'--params-file {path!r} {problem}: name a YAML parameter file')


def init_rclpy(args=None, **init_options) -> None:
    """``rclpy.init(args=args, **init_options)``; malformed ROS arguments raise BadInput."""
    import rclpy

    check_params_files(sys.argv if args is None else args)
    # A node that rcl refuses to create (a node name or namespace too long, given by remapping)
    # is refused in one line; rclpy's clean-up of the half-made node would add a two-line
    # RuntimeWarning before it.
    warnings.filterwarnings('ignore', message='Failed to fini rosout publisher',
                            category=RuntimeWarning)
    _parsing_ros_arguments(lambda: rclpy.init(args=args, **init_options))


def ros_arguments(argv) -> list:
    """``argv`` without its ROS arguments (``rclpy.utilities.remove_ros_args``), checking them
    as ``rclpy.init`` would; malformed ones raise BadInput."""
    from rclpy.utilities import remove_ros_args

    check_params_files(argv)
    return _parsing_ros_arguments(lambda: remove_ros_args(list(argv)))


class ArgumentParser(argparse.ArgumentParser):
    """argparse, with an error as one line (``PROG: error: WHAT (see --help)``) and exit 2."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {message} (see --help)\n')


def finite_option(name: str, low: float = None, high: float = None, low_open=False):
    """An argparse ``type`` for a finite number in [low, high] (``low_open``: (low, high]),
    naming ``name`` and the range when the value is not one."""
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{name} {text!r} is not a number') from None
        below = low is not None and (value <= low if low_open else value < low)
        if value != value or value in (float('inf'), float('-inf')) or below or (
                high is not None and value > high):
            allowed = ('> ' if low_open else '>= ') + f'{low:g}' if low is not None else ''
            if high is not None:
                allowed += (' and ' if allowed else '') + f'<= {high:g}'
            raise argparse.ArgumentTypeError(
                f'{name} {text!r} is not allowed: use a finite number'
                + (f' {allowed}' if allowed else ''))
        return value
    return parse


def int_option(name: str, low: int, high: int):
    """An argparse ``type`` for a whole number in [low, high], naming ``name`` and the range
    when the value is not one."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{name} {text!r} is not a whole number') from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'{name} {text!r} is not allowed: use a whole '
                                             f'number from {low} to {high}')
        return value
    return parse


FOLDER_NAME_ROOM = 16
"""Bytes a folder's name leaves free for the names of the files made after it in it (a bag's
``<name>_0.mcap``)."""


def _check_name_lengths(path, full, what, room):
    """BadInput for a path the file system cannot hold: a name above its NAME_MAX (less
    ``room`` for the last one), or the whole above PATH_MAX."""
    parent = os.path.dirname(full)
    while not os.path.isdir(parent):
        parent = os.path.dirname(parent)
    try:
        name_max, path_max = os.pathconf(parent, 'PC_NAME_MAX'), os.pathconf(parent, 'PC_PATH_MAX')
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    if len(os.fsencode(full)) + room >= path_max:
        raise BadInput(f'{what} {path[:48]!r}... is {len(os.fsencode(full))} bytes long; a path '
                       f'may be at most {path_max - room - 1} bytes here')
    names = full.split(os.sep)
    for i, name in enumerate(names):
        limit = name_max - (room if i == len(names) - 1 else 0)
        if len(os.fsencode(name)) > limit:
            raise BadInput(f'{what}: the name {name[:32]!r}... is {len(os.fsencode(name))} '
                           f'bytes long; a name may be at most {limit} bytes here')


def check_output(path: str, what: str, overwrite: bool = False, directory: bool = False,
                 how_to_overwrite: str = ''):
    """Check, before any work, that ``path`` can be written as ``what`` (a file, or with
    ``directory`` a folder the program creates): it does not exist (unless ``overwrite``, and
    then it must be of the same kind), and its parent exists and is writable or can be created.
    Raises BadInput naming the path and why (and ``how_to_overwrite``, the option that would
    allow it, when it exists)."""
    path = os.fspath(path)
    if not path:
        raise BadInput(f'{what} is empty: name a path')
    full = os.path.abspath(path)
    _check_name_lengths(path, full, what, FOLDER_NAME_ROOM if directory else 0)
    if directory and os.path.isdir(full) and not os.listdir(full):
        return  # an empty folder made for the purpose holds nothing to lose
    if os.path.lexists(full):
        if os.path.isdir(full) and not directory:
            raise BadInput(f'{what} {path!r} is a directory; name a file')
        if not overwrite:
            raise BadInput(f'{what} {path!r} exists already; choose another path'
                           + (f' or {how_to_overwrite}' if how_to_overwrite else ''))
        if directory and not os.path.isdir(full):
            raise BadInput(f'{what} {path!r} is a file; name a folder')
        if not os.access(full, os.W_OK):
            raise BadInput(f'{what} {path!r} is not writable')
        return
    parent = os.path.dirname(full)
    while not os.path.isdir(parent):
        if os.path.lexists(parent):
            raise BadInput(f'{what} {path!r}: {parent!r} is not a folder')
        parent = os.path.dirname(parent)
    try:  # a real try, not os.access: root passes that, not a read-only file system
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise BadInput(f'{what} {path!r} cannot be created in {parent!r}: '
                       f'{exc.strerror or exc}') from None
