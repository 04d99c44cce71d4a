"""What every recording job (``sil``, ``study``) does before it starts its node sets."""

import datetime
import os
import tempfile

__all__ = ['RunSetupError', 'config_dir', 'prepare_run', 'release_run']


def config_dir() -> str:
    """This package's ``config/``: one YAML parameter file per node (``road.yaml``,
    ``plant.yaml``, ``controller.yaml``, ``tuner.yaml``), the defaults the main job, the study and
    ``sil.launch.py`` all start the nodes with."""
    from ament_index_python.packages import get_package_share_directory

    return os.path.join(get_package_share_directory('qc_bringup'), 'config')


class RunSetupError(Exception):
    """The job cannot start; the message says why (printed as one line, exit status 2)."""


def prepare_run(prog: str, recordings: str, run_name=None, log_dir=None):
    """Apply the safe DDS environment, choose the recording's path and the log directory.

    Returns ``(recording path, log dir)``: ``<recordings>/<run name>`` (default
    ``<prog>_YYYY_MM_DD-HH_MM_SS``), which must not exist yet, and ``log_dir`` or a new temporary
    directory (``ROS_LOG_DIR`` goes inside it unless set).

    The recording path is made at once, empty, so that a second run given the same name fails
    now rather than after its tuning; the job empties it again (``release_run``) just before
    its recorder creates the bag there, or when it ends without one.
    """
    from qc_common.node_main import check_environment
    from qc_common.startup import BadInput, check_output

    error = check_environment()
    if error:
        raise RunSetupError(error)
    if run_name is not None and (not run_name or '/' in run_name or run_name in ('.', '..')):
        raise RunSetupError(f'--run-name {run_name!r} must be a plain directory name')
    run_name = run_name or datetime.datetime.now().strftime(f'{prog}_%Y_%m_%d-%H_%M_%S')
    path = os.path.join(recordings, run_name)
    if log_dir is not None:  # before the recording is made: a refusal leaves nothing behind
        if os.path.lexists(log_dir) and not os.path.isdir(log_dir):
            raise RunSetupError(f'--log-dir {log_dir!r} is a file; name a folder')
        try:
            check_output(log_dir, '--log-dir', overwrite=True, directory=True)
        except BadInput as exc:
            raise RunSetupError(str(exc)) from None
    if os.path.lexists(path):
        raise RunSetupError(f'{path} exists already; choose another --run-name')
    try:
        check_output(path, 'the recording', directory=True)
        os.makedirs(path)
    except BadInput as exc:
        raise RunSetupError(str(exc)) from None
    except FileExistsError:
        raise RunSetupError(f'{path} exists already (another run took that name just now); '
                            'choose another --run-name') from None
    except OSError as exc:
        raise RunSetupError(f'cannot create the recording {path}: {exc.strerror}') from None
    log_dir = log_dir or tempfile.mkdtemp(prefix=f'qc_{prog}_')
    os.makedirs(log_dir, exist_ok=True)
    os.environ.setdefault('ROS_LOG_DIR', os.path.join(log_dir, 'ros'))
    return path, log_dir


def release_run(path: str) -> None:
    """Remove the recording path ``prepare_run`` made if it is still empty (the recorder is
    about to create the bag there, or the job ends without one)."""
    try:
        os.rmdir(path)
    except OSError:
        pass  # not empty (the bag is there) or already gone
