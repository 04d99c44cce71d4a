"""What every recording job (``sil``, ``study``) does before it starts its node sets."""

import datetime
import os
import tempfile

__all__ = ['RunSetupError', 'config_dir', 'prepare_run']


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
    """
    from qc_common.node_main import check_environment

    error = check_environment()
    if error:
        raise RunSetupError(error)
    run_name = run_name or datetime.datetime.now().strftime(f'{prog}_%Y_%m_%d-%H_%M_%S')
    path = os.path.join(recordings, run_name)
    if os.path.exists(path):
        raise RunSetupError(f'{path} exists already; choose another --run-name')
    log_dir = log_dir or tempfile.mkdtemp(prefix=f'qc_{prog}_')
    os.makedirs(log_dir, exist_ok=True)
    os.environ.setdefault('ROS_LOG_DIR', os.path.join(log_dir, 'ros'))
    return path, log_dir
