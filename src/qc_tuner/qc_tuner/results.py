"""The tuner's result file (YAML) and what goes into it besides the tuning itself; read by
``qc_common.result_file.read_result``."""

import importlib.metadata
import os
import platform

import yaml

from qc_common.atomic_file import WriteFailed, atomic_write
from qc_common.result_file import read_result  # the one reader, below the tuner and the report

__all__ = ['read_result', 'software_versions', 'write_result']

_DISTRIBUTIONS = ('qc_tuner', 'qc_plant', 'qc_controller', 'qc_road', 'qc_common', 'numpy',
                  'scipy', 'control', 'PyYAML')


def software_versions() -> dict:
    """Versions of Python, ROS 2 and the libraries a result depends on."""
    versions = {'python': platform.python_version(), 'platform': platform.platform(),
                'ros_distro': os.environ.get('ROS_DISTRO', 'jazzy'),
                'rmw_implementation': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')}
    for name in _DISTRIBUTIONS:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def write_result(path: str, result: dict) -> None:
    """Write ``result`` to ``path`` (YAML; a kill or a failed write leaves any earlier file
    whole; ``WriteFailed`` names the failure)."""
    directory = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as exc:
        raise WriteFailed(f'cannot make the folder of {path!r}: {exc.strerror or exc}') from None
    with atomic_write(path) as f:
        f.write('# qc_tuner result: best_gains are K in u = -K x (settings.state_convention)\n')
        yaml.safe_dump(result, f, sort_keys=False, default_flow_style=None, width=100)

