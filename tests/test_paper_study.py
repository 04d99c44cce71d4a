"""The paper as published: poles, K and the printed responses, checked against the tests' own
model built from docs/paper_errata.md (not qc_model's) and scipy; then the study command end to
end."""

import json
import re
import subprocess

import numpy as np
import pytest
from scipy import signal
from scipy.linalg import solve_continuous_are
from support.environment import isolated_env
from support.reference_model import state_space

from qc_analysis import paper_study

# docs/paper_errata.md points 1-2: masses 1000x, actuator on the sprung mass only
AS_PUBLISHED = dict(m1=300_000.0, m2=59_000.0, k1=17_000.0, k2=180_000.0, b1=500.0, b2=1_050.0)
Q = np.diag([1.0, 22.0, 1.0, 7.0])
R = np.array([[1e-6 / 122.1343]])


def model():
    A, B, _ = state_space(actuator_on_unsprung=False, **AS_PUBLISHED)
    return A, B


def lqr():
    A, B = model()
    return (np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R)))[0]


def as_printed(z):
    """Rounded as the paper prints poles: 4 decimals (4 significant digits of the larger)."""
    return complex(round(z.real, 4), round(abs(z.imag), 4))


def test_poles_to_the_printed_four_digits():
    A, B = model()
    K = lqr()
    for matrix, printed in ((A, paper_study.PRINTED_POLES['open']),
                            (A - B @ K[None, :], paper_study.PRINTED_POLES['closed'])):
        ours = sorted({as_printed(p) for p in np.linalg.eigvals(matrix)}, key=lambda p: p.real)
        assert ours == sorted(printed, key=lambda p: p.real)
    np.testing.assert_allclose(paper_study.as_published().gains, K, rtol=1e-6)


def test_k_is_r_inverse_b_transpose_of_the_printed_p():
    _, B = model()
    from_p = (np.linalg.solve(R, B.T @ paper_study.PRINTED_P))[0]
    np.testing.assert_allclose(lqr(), from_p, rtol=1e-3)


def step_response(closed):
    A, B = model()
    if closed:
        A = A - B @ lqr()[None, :]
        B = B / (-np.linalg.solve(A, B)[0, 0])  # prescaled: the body settles at 1
    t = np.arange(0.0, 40.0, 0.01)
    _, y, _ = signal.lsim(signal.StateSpace(A, B, np.eye(4), np.zeros((4, 1))),
                          np.ones_like(t), t)
    return t, y[:, 0]


@pytest.mark.parametrize('closed, peak, peak_time', [(False, 1.2811e-4, 13.7),
                                                     (True, 1.198, 14.1)])
def test_the_printed_pothole_peaks_reproduce(closed, peak, peak_time):
    t, body = step_response(closed)
    assert body.max() == pytest.approx(peak, rel=0.03)
    assert t[np.argmax(body)] == pytest.approx(peak_time, rel=0.03)
    # and the study's own figures say the same
    study = paper_study.as_published()
    case = paper_study.PaperCase('closed' if closed else 'open', 'pothole')
    ts, ys = paper_study.long_response(study, case, 60.0, 0.01)
    figures = paper_study.paper_figures(case, ts, ys, ts, ys, study)['DofSM']
    assert figures['peak'] == pytest.approx(peak, rel=0.03)
    assert figures['peak_time'] == pytest.approx(peak_time, rel=0.03)


def test_the_study_command_end_to_end(tmp_path):
    """Reduced form: every part through a node set, the document, and the node set's as-
    published open-loop run equal to the tests' own integration of the same model."""
    env = isolated_env(tmp_path / 'ros_log')
    output = tmp_path / 'docs' / 'paper_study.md'
    out = subprocess.run(['ros2', 'run', 'qc_bringup', 'study', '--reduced', '--output',
                          str(output), '--recordings', str(tmp_path / 'rec'), '--run-name', 's'],
                         env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    text = output.read_text()
    for number in range(3, 9):
        assert f'### Table {number}:' in text
    assert '| open loop | -0.0133 ± 1.8286j, -0.0007 ± 0.2274j |' in text
    ride = text.split('### Ride on ISO 8608 class C at 20 m/s')[1].split('## 3.')[0]
    assert re.search(r'\| passive \| [\d.]+ \|', ride) and '| pso_tuned |' in ride
    for name in ['poles.png'] + [f'fig{n}.png' for n in range(11, 17)]:
        assert (tmp_path / 'docs' / 'paper_study' / name).stat().st_size > 10_000
    # the bag's open-loop pot-hole states against lsim of the tests' own model
    from support.bags import read_bag

    messages = read_bag(tmp_path / 'rec' / 's' / 'paper')
    settings = [json.loads(m.data) for m in messages['/study_paper/episode_settings']]
    assert settings[0]['episode'] == 'paper_open_pothole'
    assert settings[0]['nodes']['plant']['road_input'] == 'force'
    states = messages['/study_paper/state'][:3001]
    body = np.array([m.position[0] for m in states])
    t = np.arange(len(body)) * 0.01
    A, B = model()
    _, expected, _ = signal.lsim(signal.StateSpace(A, B, np.eye(4), np.zeros((4, 1))),
                                 np.ones_like(t), t)
    np.testing.assert_allclose(body, expected[:, 0], rtol=0, atol=1e-9 * np.abs(body).max())
