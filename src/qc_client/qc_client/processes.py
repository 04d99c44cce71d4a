"""Starting and stopping node sets as separate processes with ``ros2 run``."""

from dataclasses import dataclass
import os
import signal
import subprocess
import time

__all__ = ['NodeProcess', 'SetProcesses', 'ros_args', 'start_node']


def ros_args(namespace: str = '', parameters=None, param_files=()) -> list:
    """``--ros-args`` for a namespace, ``-p name:=value`` pairs and parameter files."""
    args = ['--ros-args']
    if namespace:
        args += ['-r', f'__ns:={namespace}']
    for path in param_files:
        args += ['--params-file', str(path)]
    for name, value in (parameters or {}).items():
        args += ['-p', f'{name}:={_yaml(value)}']
    return args


def _yaml(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_yaml(v) for v in value) + ']'
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass
class NodeProcess:
    """One ``ros2 run`` process in its own process group, its output in ``log_path``."""

    name: str
    process: subprocess.Popen
    log_path: str

    def stop(self, timeout_sec: float = 10.0) -> int:
        """SIGINT to the process group (as Ctrl-C would), SIGKILL if it does not exit."""
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGINT)
                self.process.wait(timeout=timeout_sec)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=timeout_sec)
            except ProcessLookupError:
                pass
        return self.process.returncode

    def log(self) -> str:
        with open(self.log_path, encoding='utf-8', errors='replace') as f:
            return f.read()

    def wait_for_output(self, text: str, timeout_sec: float, pause=time.sleep) -> bool:
        """Wait until ``text`` appears in the process's output; False on timeout or exit.
        ``pause(seconds)`` is called between looks (e.g. a spinner's ``spin_some``, so the
        caller's node keeps being served meanwhile)."""
        deadline = time.monotonic() + timeout_sec
        while time.monotonic() < deadline:
            if text in self.log():
                return True
            if self.process.poll() is not None:
                return text in self.log()
            pause(0.05)
        return False


def _die_with_parent(parent: int):
    """What the child runs before ``ros2 run``: SIGINT (Ctrl-C, which ``ros2 run`` passes on to
    its node) once the process that started it is gone, however it died (even SIGKILL: no
    clean-up of its own runs then). The tools start their children from the main thread, whose
    end is the process's. ``prctl`` is looked up here, in the parent: between fork and exec the
    child only calls it (no loading, while other threads may hold the loader's lock)."""
    import ctypes

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not Linux: nothing to arrange
        return None
    PR_SET_PDEATHSIG = 1

    def arrange():
        prctl(PR_SET_PDEATHSIG, int(signal.SIGINT))
        if os.getppid() != parent:  # it died before the arrangement was made
            os.kill(os.getpid(), signal.SIGINT)
    return arrange


def start_node(package: str, executable: str, args=(), log_path=os.devnull, env=None,
               name=None) -> NodeProcess:
    """``ros2 run package executable args...`` in a new process group, stopped (SIGINT) when
    the process that started it dies."""
    with open(log_path, 'w') as log:
        process = subprocess.Popen(['ros2', 'run', package, executable, *args],
                                   stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, env=env,
                                   start_new_session=True,
                                   preexec_fn=_die_with_parent(os.getpid()))
    return NodeProcess(name or executable, process, str(log_path))


class SetProcesses:
    """The road, plant and controller of one namespace, as three ``ros2 run`` processes; with
    ``config_dir``, each with ``--params-file <config_dir>/<node>.yaml`` (``-p`` values given here
    still win); without ``with_controller``, road and plant only (the user runs a controller of
    their own)."""

    def __init__(self, namespace='', road=None, plant=None, controller=None, log_dir='.',
                 env=None, config_dir=None, with_controller=True):
        tag = namespace.strip('/').replace('/', '_') or 'root'
        self.namespace = namespace
        files = {exe: [os.path.join(config_dir, f'{exe}.yaml')] if config_dir else []
                 for exe in ('road', 'plant', 'controller')}
        self.nodes = [
            start_node(pkg, exe, ros_args(namespace, params, files[exe]),
                       os.path.join(log_dir, f'{tag}_{exe}.log'), env, exe)
            for pkg, exe, params in (('qc_road', 'road', road), ('qc_plant', 'plant', plant),
                                     ('qc_controller', 'controller', controller))
            if with_controller or exe != 'controller']

    def exited(self):
        """Nodes that are no longer running, with their exit codes."""
        return {n.name: n.process.returncode for n in self.nodes if n.process.poll() is not None}

    def stop(self):
        for node in self.nodes:
            node.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
