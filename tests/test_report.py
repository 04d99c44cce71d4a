"""The main job's recording and its report, checked with code that shares nothing with them.

The main job (``ros2 run qc_bringup sil``) runs once for the module; its bag is read back with
``rosbags`` (its own CDR decoder and the message definitions stored in the bag), and the report's
figures are recomputed here with numpy and scipy from those messages.
"""

import csv
import json
import math
import re
import subprocess

import numpy as np
import pytest
from scipy import signal
from support.bags import read_bag
from support.environment import isolated_env
from support.reference_model import TABLE1, closed_loop_trajectory, second_order, state_space
from support.ride import iso_wk
import yaml

ROADS = 'pothole,rough'
CONTROLLERS = 'open_loop,lqr_deflection,tuned'
DURATION = 2.5
DT = 0.001
NAMESPACE = '/sil'
EPISODES = [f'{r}_{c}' for r in ROADS.split(',') for c in CONTROLLERS.split(',')]


@pytest.fixture(scope='module')
def main_job(tmp_path_factory):
    root = tmp_path_factory.mktemp('main_job')
    env = isolated_env(root / 'ros_log')
    out = subprocess.run(['ros2', 'run', 'qc_bringup', 'sil', '--roads', ROADS,
                          '--controllers', CONTROLLERS, '--duration', str(DURATION),
                          '--recordings', str(root / 'recordings'), '--run-name', 'job',
                          '--log-dir', str(root / 'logs'), '--live', '--live-port', '0'],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return out.stdout, root / 'recordings' / 'job'


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def episodes_from(messages):
    """{episode name: (t, positions, velocities, force)} from the bag's own messages: the
    started reports name the runs in order; each run's states begin at stamp 0."""
    statuses = [json.loads(m.data) for m in messages[f'{NAMESPACE}/episode_status']]
    names = [s['episode'] for s in statuses if s['event'] == 'started']
    runs, forces = [], []
    for target, topic in ((runs, 'state'), (forces, 'actuator_force')):
        for msg in messages[f'{NAMESPACE}/{topic}']:
            t = stamp(msg)
            if t == 0.0 and target and [s for s, _ in target[-1]] == [0.0]:
                target[-1] = [(t, msg)]  # the plant repeats state 0 until it is answered
            elif t == 0.0:
                target.append([(t, msg)])
            elif t > target[-1][-1][0]:
                target[-1].append((t, msg))
    assert len(runs) == len(names) == len(forces)
    out = {}
    for name, run, force_run in zip(names, runs, forces):
        by_time = {t: float(m.effort[0]) for t, m in force_run}
        t = np.array([t for t, _ in run])
        out[name] = (t, np.array([m.position for _, m in run]),
                     np.array([m.velocity for _, m in run]),
                     np.array([by_time.get(ti, np.nan) for ti in t]))
    return out


def read_csv(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def test_main_job_records_every_run_with_its_settings(main_job):
    stdout, bag = main_job
    # --live: the live view served the set, on a port of its own choosing, and said where
    assert re.search(r'^live view: ws://127\.0\.0\.1:[1-9]\d*\b', stdout, re.M), stdout
    for name in EPISODES:
        assert f'{name}: done, {round(DURATION / DT)} steps' in stdout
    messages = read_bag(bag)
    settings = [json.loads(m.data) for m in messages[f'{NAMESPACE}/episode_settings']]
    assert [s['episode'] for s in settings] == EPISODES
    for s in settings:
        road, plant, controller = (s['nodes'][n] for n in ('road', 'plant', 'controller'))
        assert plant['dt'] == DT and plant['duration'] == DURATION
        assert plant['vehicle'] == 'table1' and plant['sprung_mass'] == -1.0
        assert {'input_timeout', 'divergence_limit', 'use_sim_time'} <= set(plant)
        assert road['profile'] == s['episode'].split('_')[0]
        assert len(controller['gains']) == 4 and 'lqr_q_diag' in controller
        assert 'qc_bringup sil' in s['extra']['command_line']
    # the tuning step's result is in the bag, and its gains drove the tuned runs
    tuning = yaml.safe_load((bag / 'tuning.yaml').read_text())
    assert tuning['episodes_scored'] == 12 * 15 and len(tuning['history']) == 15
    assert 'iteration 15/15: best ITSE' in stdout
    for s in settings:
        if s['episode'].endswith('_tuned'):
            assert s['nodes']['controller']['gains'] == tuning['best_gains']
    lqr = next(s for s in settings if s['episode'] == 'pothole_lqr_deflection')
    assert lqr['nodes']['controller']['state_convention'] == 'deflection'
    np.testing.assert_allclose(lqr['nodes']['controller']['gains'],
                               [291.6, 2913.9, -21333.0, -1885.4], rtol=2e-4)
    # every state the plant published is in the bag
    finished = {json.loads(m.data)['episode']: json.loads(m.data)
                for m in messages[f'{NAMESPACE}/episode_status']
                if json.loads(m.data)['event'] == 'finished'}
    episodes = episodes_from(messages)
    for name, (t, _, _, force) in episodes.items():
        assert len(t) == finished[name]['states'] == round(DURATION / DT) + 1
        np.testing.assert_allclose(t, np.arange(len(t)) * DT, atol=1e-9)
        assert np.isfinite(force).all()


def test_report_agrees_with_independent_figures(main_job):
    stdout, bag = main_job
    report_dir = bag / 'report'
    assert '### z1 - z2 [mm]' in stdout and str(report_dir / 'poles.png') in stdout
    response = {(r['episode'], r['signal']): r for r in read_csv(report_dir / 'response.csv')}
    ride = {r['episode']: r for r in read_csv(report_dir / 'ride.csv')}
    assert set(ride) == set(EPISODES)
    M, C, K, F_u, _, _ = second_order(**TABLE1)
    static_load = (TABLE1['m1'] + TABLE1['m2']) * 9.80665
    wk = iso_wk()
    onset = 0.5  # the main job's roads start there
    for name, (t, p, v, u) in episodes_from(read_bag(bag)).items():
        signals = {'z1': p[:, 0], "z1'": v[:, 0], 'z2': p[:, 1], "z2'": v[:, 1],
                   'z1 - z2': p[:, 0] - p[:, 1]}
        for signal_name, y in signals.items():
            row = response[(name, signal_name)]
            scale = 1e3  # mm, mm/s
            after = t >= onset - 1e-12
            i_peak = np.flatnonzero(after)[np.argmax(y[after])]
            i_trough = np.flatnonzero(after)[np.argmin(y[after])]
            assert float(row['peak']) == pytest.approx(y[i_peak] * scale, rel=1e-9)
            assert float(row['peak_time_s']) == pytest.approx(t[i_peak] - onset, abs=1e-9)
            assert float(row['trough']) == pytest.approx(y[i_trough] * scale, rel=1e-9,
                                                         abs=1e-12)
            assert float(row['trough_time_s']) == pytest.approx(t[i_trough] - onset, abs=1e-9)
        if name == 'pothole_lqr_deflection':
            # a step of the body: 2 % settling, 10-90 % and 0-100 % rise, steady state
            z1 = p[:, 0]
            final, size = z1[-1], abs(z1[-1] - z1[0])
            last_out = np.flatnonzero(np.abs(z1 - final) > 0.02 * size)[-1]
            row = response[(name, 'z1')]
            assert float(row['settling_time_2pct_s']) == pytest.approx(
                t[last_out + 1] - onset, abs=1e-9)
            t10 = t[np.argmax(z1 >= z1[0] + 0.1 * (final - z1[0]))]
            t90 = t[np.argmax(z1 >= z1[0] + 0.9 * (final - z1[0]))]
            t100 = t[np.argmax(z1 >= final)]
            assert float(row['rise_time_10_90_s']) == pytest.approx(t90 - t10, abs=1e-9)
            assert float(row['rise_time_0_100_s']) == pytest.approx(t100 - onset, abs=1e-9)
            assert float(row['steady_state']) == pytest.approx(final * 1e3, rel=1e-9)
        if name.startswith('rough'):  # never settles: no settling or rise time
            assert math.isnan(float(response[(name, 'z1')]['settling_time_2pct_s']))
        # ride: body acceleration from the equations of motion, Wk by lsim, the rest by numpy
        q, q_rate = p[:, :2].T, v[:, :2].T
        body = np.linalg.solve(M, -C @ q_rate - K @ q + np.outer(F_u, u))[0]
        weighted = signal.lsim(wk, body, t)[1]
        tire_load = TABLE1['k2'] * (p[:, 2] - p[:, 1]) + TABLE1['b2'] * (v[:, 2] - v[:, 1])
        figures = ride[name]
        rms = lambda x: np.sqrt(np.mean(np.square(x)))  # noqa: E731
        assert float(figures['rms_body_acceleration_m_s2']) == pytest.approx(rms(body),
                                                                             rel=1e-6)
        assert float(figures['wk_rms_acceleration_m_s2']) == pytest.approx(rms(weighted),
                                                                           rel=1e-3)
        assert float(figures['vdv_m_s1_75']) == pytest.approx(
            (np.sum(weighted ** 4) * DT) ** 0.25, rel=1e-3)
        assert float(figures['rms_suspension_travel_mm']) == pytest.approx(
            rms(p[:, 0] - p[:, 1]) * 1e3, rel=1e-9)
        assert float(figures['rms_dynamic_tire_load_n']) == pytest.approx(rms(tire_load),
                                                                          rel=1e-9)
        assert float(figures['dynamic_tire_load_share_pct']) == pytest.approx(
            100 * rms(tire_load) / static_load, rel=1e-9)
        assert float(figures['peak_force_n']) == pytest.approx(np.max(np.abs(u)), rel=1e-9,
                                                               abs=1e-12)


def test_report_plots_are_real_images(main_job):
    from matplotlib.image import imread

    _, bag = main_job
    plots = sorted((bag / 'report').glob('*.png'))
    assert {p.name for p in plots} >= {'poles.png', 'time_pothole_0_1_m_from_0_5_s.png'}
    assert len(plots) == 3  # one per road, and the pole map
    for path in plots:
        image = imread(path)
        assert image.shape[0] >= 400 and image.shape[1] >= 600, path
        colours = np.unique(image.reshape(-1, image.shape[2]), axis=0)
        assert len(colours) > 10, path


def test_report_command_line(main_job, tmp_path, ros_env):
    _, bag = main_job
    out = subprocess.run(['ros2', 'run', 'qc_analysis', 'report', str(bag), '-o',
                          str(tmp_path / 'again'), '--no-plots', '--quiet'],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / 'again' / 'report.md').read_text() == \
        (bag / 'report' / 'report.md').read_text().split('\n## Plots')[0]
    missing = subprocess.run(['ros2', 'run', 'qc_analysis', 'report', str(tmp_path / 'nope')],
                             env=ros_env, capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2
    assert missing.stderr.count('\n') == 1 and 'nope' in missing.stderr


def _tuning_episode_itse_and_peak_force(gains, convention, amplitude=0.1):
    """ITSE of z1 - zr and peak |u| on the main job's tuning episode (pot-hole 0.1 m at 0.5 s,
    dt 4 ms, 3 s; or ``amplitude`` [m]), from the tests' own model and exact step."""
    dt = 0.004
    time = np.arange(round(3.0 / dt) + 1) * dt
    road = np.where(time >= 0.5 - 1e-12, amplitude, 0.0)
    states, forces = closed_loop_trajectory(road, gains, convention, dt)
    weighted = time * (states[:, 0] - road) ** 2
    return float(np.sum(np.diff(time) * (weighted[1:] + weighted[:-1])) / 2), \
        float(np.abs(forces).max())


def _plain_lqr(convention):
    """Q = 1000 I, R = 1e-4 by python-control on the tests' own model."""
    import control

    A, B, _ = state_space(**TABLE1)
    if convention == 'deflection':  # x_d = T x - zr e3: the same A and B in T's coordinates
        T = np.array([[1.0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        A, B = T @ A @ np.linalg.inv(T), T @ B
    K, _, _ = control.lqr(A, B, 1000.0 * np.eye(4), 1e-4)
    return np.asarray(K).ravel()


def test_the_default_tuning_beats_passive_and_both_plain_lqrs_with_no_more_force(main_job):
    stdout, bag = main_job
    tuning = yaml.safe_load((bag / 'tuning.yaml').read_text())
    assert tuning['settings']['search_space'] == 'lqr_weights'
    assert tuning['settings']['seed_designs'] == ['lqr']
    tuned, tuned_peak = _tuning_episode_itse_and_peak_force(
        tuning['best_gains'], tuning['settings']['state_convention'])
    passive, _ = _tuning_episode_itse_and_peak_force([0.0] * 4, 'absolute')
    lqr = {c: _tuning_episode_itse_and_peak_force(_plain_lqr(c), c)
           for c in ('absolute', 'deflection')}
    assert tuned < passive and all(tuned < itse for itse, _ in lqr.values()), (tuned, lqr)
    assert tuned_peak <= max(peak for _, peak in lqr.values()) * (1 + 1e-9)
    # the tuner's own figures, measured over DDS, agree with these: on the training road
    comparison = tuning['comparison']['training']
    assert comparison['cost']['tuned'] == pytest.approx(tuned, rel=1e-6)
    assert comparison['cost']['passive'] == pytest.approx(passive, rel=1e-6)
    assert comparison['cost']['lqr_deflection'] == pytest.approx(lqr['deflection'][0], rel=1e-6)
    best_lqr = min(itse for itse, _ in lqr.values())
    assert comparison['vs_best_lqr_percent'] == pytest.approx(100 * (tuned / best_lqr - 1),
                                                              abs=1e-4)
    assert comparison['vs_passive_percent'] < -50 and comparison['vs_best_lqr_percent'] < 0
    assert tuning['best_metrics']['pothole']['force_peak'] == pytest.approx(tuned_peak, rel=1e-6)
    # and on the validation pot-holes (0.8 and 1.2 times as deep), the headline
    headline = tuning['comparison']
    assert headline['on'] == 'validation'
    assert set(tuning['validation']['roads']) == {'pothole_x0.8', 'pothole_x1.2'}
    validated = np.mean([_tuning_episode_itse_and_peak_force(
        tuning['best_gains'], tuning['settings']['state_convention'], a)[0]
        for a in (0.08, 0.12)])
    assert headline['cost']['tuned'] == pytest.approx(validated, rel=1e-6)
    assert headline['best_baseline'] == 'lqr_deflection'
    report = (bag / 'report' / 'report.md').read_text()
    assert report.splitlines()[0].startswith('**The tuned gains beat the best baseline, '
                                             '`lqr_deflection`')
    assert '| controller | design | validation | vs passive | vs lqr_deflection |' in report
    assert 'against the best baseline (lqr_deflection)' in stdout
