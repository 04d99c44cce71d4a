"""Lint as a test: ruff over the packages, tools, tests and benchmarks."""

from pathlib import Path
import shutil
import subprocess

ROOT = Path(__file__).resolve().parent.parent


def test_ruff_is_clean():
    ruff = shutil.which('ruff')
    assert ruff, 'ruff is installed by ./setup.sh'
    result = subprocess.run([ruff, 'check', 'src', 'tools', 'tests', 'bench'], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
