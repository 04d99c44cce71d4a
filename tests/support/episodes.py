"""What the DDS tests share about episodes: the test road, a known LQR gain, the check that
a received episode equals an independent exact integration, and ways to drive a set."""

import subprocess

import numpy as np

from qc_client.sil_client import SilClient
from qc_common.episode import Outcome
from support.reference_model import closed_loop_trajectory

DT = 0.001
POTHOLE = {'profile': 'pothole', 'amplitude': 0.1, 'start_time': 0.2}
LQR_K = [291.6164657905, 2918.832201005, -21633.33028233, -1884.789136115]


def assert_matches_exact_integration(result, gains, convention):
    """The received trajectory equals an independent exact integration to 1e-9 relative."""
    assert result.outcome is Outcome.DONE
    n = result.status.steps + 1
    assert len(result.time) == n
    np.testing.assert_allclose(result.time, np.arange(n) * DT, rtol=0, atol=1e-12)
    road = result.positions[:, 2]
    np.testing.assert_array_equal(road, np.where(result.time >= 0.2 - 1e-12, 0.1, 0.0))
    states, forces = closed_loop_trajectory(road, gains, convention, DT)
    received = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                                result.positions[:, 1], result.velocities[:, 1]])
    scale = np.abs(states).max(axis=0)
    assert scale.min() > 0
    # relative to each state's own scale over the run (it crosses zero)
    np.testing.assert_allclose(received / scale, states / scale, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(result.force, forces, rtol=1e-9,
                               atol=1e-9 * max(np.abs(forces).max(), 1.0))


def connect(ros_node, namespace=''):
    node, spinner = ros_node
    client = SilClient(node, spinner, namespace)
    client.wait_until_connected(timeout_sec=20.0)
    return client



def ros2(env, spinner, *args, timeout=30.0):
    """Run a ``ros2`` command while the test's node keeps spinning (and so keeps up with the
    loop's data); return (exit code, stdout + stderr)."""
    with subprocess.Popen(['ros2', *args], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True) as proc:
        if not spinner.spin_until(lambda: proc.poll() is not None, timeout):
            proc.kill()
        return proc.wait(), proc.stdout.read()
