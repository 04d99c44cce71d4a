"""The report's actuator, wheel and estimator figures, from small bags written here as a plant
with a force-limited, lagging actuator and an estimating controller would leave them.

Messages are serialised by rclpy (not the project's CDR encoder) into bags of the project's own
writer; every figure is recomputed here with numpy from the arrays the test wrote.
"""

import csv
import json
import math
import subprocess

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from support.reference_model import TABLE1, state_space

from qc_bag.bag_writer import BagWriter

NAMESPACE = '/car'
DT = 0.001
STEPS = 200
FORCE_LIMIT = 1500.0  # [N]
LAG = 0.005           # the actuator's time constant [s]
STATE_NAMES = ['sprung_mass', 'unsprung_mass', 'road']
SENSOR_NAMES = ['body_acceleration', 'wheel_acceleration', 'suspension_deflection']
# (csv column of the RMS error, of its % of range; column of the deflection states below)
ESTIMATE_COLUMNS = (('estimate_rms_travel_mm', 'estimate_rms_travel_pct', 0),
                    ('estimate_rms_body_rate_mm_s', 'estimate_rms_body_rate_pct', 1),
                    ('estimate_rms_tire_deflection_mm', 'estimate_rms_tire_deflection_pct', 2),
                    ('estimate_rms_wheel_rate_mm_s', 'estimate_rms_wheel_rate_pct', 3))


def joint_state(stamp_ns, names, position=(), velocity=(), effort=()):
    msg = JointState(name=list(names), position=[float(x) for x in position],
                     velocity=[float(x) for x in velocity], effort=[float(x) for x in effort])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 10**9)
    return serialize_message(msg)


def string(text):
    return serialize_message(String(data=text))


def make_run(seed, estimated, time_airborne):
    """Arrays of one episode: true states, commanded and applied force, sensor readings and
    (``estimated``) a noisy estimate in the estimator's coordinates."""
    rng = np.random.default_rng(seed)
    t = np.arange(STEPS + 1) * DT
    w_road, w_body, w_wheel = 2 * np.pi * 2.0, 2 * np.pi * 1.3, 2 * np.pi * 9.0
    zr, zr_rate = 0.02 * np.sin(w_road * t), 0.02 * w_road * np.cos(w_road * t)
    z1, z1_rate = 0.015 * np.sin(w_body * t + 0.3), 0.015 * w_body * np.cos(w_body * t + 0.3)
    z2 = zr + 0.003 * np.sin(w_wheel * t)
    z2_rate = zr_rate + 0.003 * w_wheel * np.cos(w_wheel * t)
    force = 2500.0 * np.sin(2 * np.pi * 4.0 * t) + rng.normal(0.0, 50.0, t.size)
    applied = np.zeros(t.size)  # over the step ending at t_k: the command of t_{k-1}, limited
    for k in range(1, t.size):
        target = np.clip(force[k - 1], -FORCE_LIMIT, FORCE_LIMIT)
        applied[k] = applied[k - 1] + (1.0 - math.exp(-DT / LAG)) * (target - applied[k - 1])
    run = {'t': t, 'positions': np.column_stack([z1, z2, zr]),
           'velocities': np.column_stack([z1_rate, z2_rate, zr_rate]), 'force': force,
           'applied': applied, 'sensors': rng.normal(0.0, 1.0, (t.size, 3)),
           'time_airborne': time_airborne}
    if estimated:
        noise = rng.normal(0.0, 1.0, (t.size, 4)) * [1e-3, 5e-3, 2e-4, 2e-2]
        travel, tire = z1 - z2 + noise[:, 0], z2 - zr + noise[:, 2]
        # heights above the road under the wheel: [z1 - zr, z2 - zr, 0]
        run['estimate_positions'] = np.column_stack([travel + tire, tire, np.zeros(t.size)])
        run['estimate_velocities'] = np.column_stack([z1_rate + noise[:, 1],
                                                      z2_rate + noise[:, 3], zr_rate])
    return run


def settings_json(name, estimated, controller=None):
    return json.dumps({'episode': name, 'namespace': NAMESPACE, 'extra': {}, 'nodes': {
        'road': {'profile': 'rough', 'amplitude': 0.02, 'frequency': 2.0, 'start_time': 0.05},
        'plant': {'vehicle': 'table1', 'dt': DT, 'duration': STEPS * DT,
                  'force_limit': FORCE_LIMIT, 'actuator_time_constant': LAG,
                  'tire_lift_off': True, 'noise_std': [0.1, 0.1, 1e-4],
                  'noise_bias': [0.0, 0.0, 0.0], 'noise_seed': 3},
        'controller': {'gains': [291.6, 2913.9, -21333.0, -1885.4],
                       'state_convention': 'deflection',
                       'state_source': 'estimator' if estimated else 'state',
                       'process_noise': 1.0, 'sensor_noise': 0.1, **(controller or {})}}})


def write_bag(path, runs, new_topics=True, estimate_names=STATE_NAMES, skip=None):
    """Write ``runs`` ({name: make_run(...)}) one after another, as the recorder would have
    received them; ``skip``: {topic: steps whose message is left out}."""
    skip = skip or {}
    writer = BagWriter(str(path))
    topics = {'state': 'sensor_msgs/msg/JointState', 'actuator_force': 'sensor_msgs/msg/JointState',
              'episode_status': 'std_msgs/msg/String', 'episode_settings': 'std_msgs/msg/String'}
    if new_topics:
        topics.update({name: 'sensor_msgs/msg/JointState'
                       for name in ('actuator_applied', 'sensors', 'state_estimate')})
    for name, type_name in topics.items():
        writer.add_topic(f'{NAMESPACE}/{name}', type_name)
    clock = [10**9]

    def put(topic, data):
        clock[0] += 10_000  # 10 us between messages as received
        writer.write(f'{NAMESPACE}/{topic}', data, clock[0])

    for name, run in runs.items():
        put('episode_settings', string(settings_json(name, 'estimate_positions' in run,
                                                     run.get('controller'))))
        put('episode_status', string(json.dumps({'episode': name, 'event': 'started', 'dt': DT,
                                                 'duration': STEPS * DT,
                                                 'episode_id': name[:4]})))
        for k, t in enumerate(run['t']):
            stamp = round(t * 1e9)
            p, v = run['positions'][k], run['velocities'][k]
            for _ in range(3 if k == 0 else 1):  # the plant repeats state 0 until answered
                put('state', joint_state(stamp, STATE_NAMES, p, v))
            if new_topics and k not in skip.get('actuator_applied', ()):
                put('actuator_applied', joint_state(stamp, ['actuator'],
                                                    effort=[run['applied'][k]]))
            if new_topics and k not in skip.get('sensors', ()):
                put('sensors', joint_state(stamp, SENSOR_NAMES, run['sensors'][k]))
            put('actuator_force', joint_state(stamp, ['actuator'], effort=[run['force'][k]]))
            if 'estimate_positions' in run and k not in skip.get('state_estimate', ()):
                put('state_estimate', joint_state(stamp, estimate_names,
                                                  run['estimate_positions'][k],
                                                  run['estimate_velocities'][k]))
        finished = {'episode': name, 'event': 'finished', 'outcome': 'done', 'steps': STEPS,
                    'states': STEPS + 1, 'sim_time': STEPS * DT, 'wall_time': 0.5,
                    'reason': ''}
        if run['time_airborne'] is not None:
            finished['time_airborne'] = run['time_airborne']
        put('episode_status', string(json.dumps(finished)))
        clock[0] += 10**8  # the next episode is set up
    writer.close()


def rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def read_csv(path):
    with open(path, newline='') as f:
        return {row['episode']: row for row in csv.DictReader(f)}


@pytest.fixture
def two_runs():
    """A run on the true state, then one on an estimate (so the estimate topic has fewer
    episodes than the state topic)."""
    return {'rough_true_state': make_run(1, estimated=False, time_airborne=0.0),
            'rough_estimator': make_run(2, estimated=True, time_airborne=0.0421)}


def test_the_report_gives_the_forces_time_airborne_and_estimation_errors(ros_env, tmp_path,
                                                                        two_runs):
    from matplotlib.image import imread

    bag, out = tmp_path / 'realistic', tmp_path / 'out'
    missing = {'actuator_applied': (70,), 'state_estimate': (50, 51)}
    write_bag(bag, two_runs, skip=missing)
    proc = subprocess.run(['ros2', 'run', 'qc_analysis', 'report', str(bag), '-o', str(out),
                           '--quiet'], env=ros_env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(out / 'realistic.csv')
    assert set(rows) == set(two_runs)
    for name, run in two_runs.items():
        row = rows[name]
        applied = np.delete(run['applied'], missing['actuator_applied'])
        assert float(row['peak_force_n']) == pytest.approx(np.abs(run['force']).max(), rel=1e-12)
        assert float(row['rms_force_n']) == pytest.approx(rms(run['force']), rel=1e-12)
        assert float(row['peak_applied_force_n']) == pytest.approx(np.abs(applied).max(),
                                                                   rel=1e-12)
        assert float(row['peak_applied_force_n']) <= FORCE_LIMIT
        assert float(row['rms_applied_force_n']) == pytest.approx(rms(applied), rel=1e-12)
        assert float(row['time_airborne_s']) == run['time_airborne']
    # the estimate, in the coordinates it can observe, against the truth at the same stamps
    run = two_runs['rough_estimator']
    p, v = run['positions'], run['velocities']
    ep, ev = run['estimate_positions'], run['estimate_velocities']
    truth = np.column_stack([p[:, 0] - p[:, 1], v[:, 0], p[:, 1] - p[:, 2], v[:, 1]])
    estimate = np.column_stack([ep[:, 0] - ep[:, 1], ev[:, 0], ep[:, 1], ev[:, 1]])
    kept = np.setdiff1d(np.arange(STEPS + 1), missing['state_estimate'])
    for column, share, i in ESTIMATE_COLUMNS:
        error = rms(estimate[kept, i] - truth[kept, i])
        state_range = truth[:, i].max() - truth[:, i].min()
        assert float(rows['rough_estimator'][column]) == pytest.approx(error * 1e3, rel=1e-9)
        assert float(rows['rough_estimator'][share]) == pytest.approx(
            100 * error / state_range, rel=1e-9)
        assert math.isnan(float(rows['rough_true_state'][column]))
        assert math.isnan(float(rows['rough_true_state'][share]))
    # the section and the estimate plot, for the run with an estimate only
    report = (out / 'report.md').read_text()
    assert '## Actuator, wheel and estimator' in report and '### Estimation error' in report
    assert '| rough_estimator | ' in report.split('### Estimation error')[1]
    assert '| rough_true_state | ' not in report.split('### Estimation error')[1]
    assert '0.0421' in report.split('## Actuator, wheel and estimator')[1]
    plots = sorted(p.name for p in out.glob('estimate_*.png'))
    assert plots == ['estimate_rough_estimator.png']
    assert '`estimate_rough_estimator.png`' in report.split('## Plots')[1]
    image = imread(out / plots[0])
    assert image.shape[0] >= 400 and image.shape[1] >= 600
    assert len(np.unique(image.reshape(-1, image.shape[2]), axis=0)) > 10


def test_the_new_topics_are_read_at_the_state_stamps(tmp_path, two_runs):
    from qc_analysis.recorded_episodes import read_episodes

    bag = tmp_path / 'realistic'
    write_bag(bag, two_runs, skip={'sensors': (10, 11), 'state_estimate': (1, 99)})
    episodes = {e.name: e for e in read_episodes(bag)}
    assert list(episodes) == list(two_runs)
    for name, run in two_runs.items():
        e = episodes[name]
        np.testing.assert_allclose(e.time, run['t'], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(e.applied_force, run['applied'])
        assert np.isnan(e.sensors[[10, 11]]).all()
        np.testing.assert_array_equal(np.delete(e.sensors, [10, 11], axis=0),
                                      np.delete(run['sensors'], [10, 11], axis=0))
        assert e.time_airborne == run['time_airborne']
    assert episodes['rough_true_state'].estimate_positions is None
    assert episodes['rough_true_state'].estimate_velocities is None
    e, run = episodes['rough_estimator'], two_runs['rough_estimator']
    for got, wrote in ((e.estimate_positions, run['estimate_positions']),
                       (e.estimate_velocities, run['estimate_velocities'])):
        assert got.shape == (STEPS + 1, 3) and np.isnan(got[[1, 99]]).all()
        np.testing.assert_array_equal(np.delete(got, [1, 99], axis=0),
                                      np.delete(wrote, [1, 99], axis=0))


def test_foreign_applied_and_sensor_messages_are_skipped(tmp_path):
    from qc_analysis.recorded_episodes import read_episodes

    run = make_run(3, estimated=False, time_airborne=None)
    bag = tmp_path / 'odd'
    writer = BagWriter(str(bag))
    for name in ('state', 'actuator_applied', 'sensors'):
        writer.add_topic(f'{NAMESPACE}/{name}', 'sensor_msgs/msg/JointState')
    for k, t in enumerate(run['t']):
        stamp, log_time = round(t * 1e9), 10**9 + k * 10**6
        writer.write(f'{NAMESPACE}/state', joint_state(stamp, STATE_NAMES, run['positions'][k],
                                                       run['velocities'][k]), log_time)
        applied = (['motor'], [run['applied'][k]]) if k == 5 else (['actuator'],
                                                                    [run['applied'][k]])
        writer.write(f'{NAMESPACE}/actuator_applied',
                     joint_state(stamp, applied[0], effort=applied[1]), log_time + 1)
        values = run['sensors'][k][:2] if k == 7 else run['sensors'][k]
        writer.write(f'{NAMESPACE}/sensors', joint_state(stamp, SENSOR_NAMES, values),
                     log_time + 2)
    writer.write(f'{NAMESPACE}/sensors', b'\x00\x01\x00\x00\x01', 10**9 + 10**8)  # torn
    writer.close()
    (e,) = read_episodes(bag)
    assert np.isnan(e.applied_force[5]) and np.isnan(e.sensors[7]).all()
    np.testing.assert_array_equal(np.delete(e.applied_force, 5), np.delete(run['applied'], 5))
    np.testing.assert_array_equal(np.delete(e.sensors, 7, axis=0),
                                  np.delete(run['sensors'], 7, axis=0))
    assert e.estimate_positions is None and e.time_airborne is None


def test_an_estimate_with_other_names_is_refused_naming_them(tmp_path, two_runs):
    from qc_analysis.report import build_report

    bag = tmp_path / 'renamed'
    write_bag(bag, two_runs, estimate_names=['body', 'wheel', 'ground'])
    with pytest.raises(ValueError, match=r"state_estimate.*\['body', 'wheel', 'ground'\]"):
        build_report([str(bag)], str(tmp_path / 'out'), plots=False)


def test_a_bag_without_the_new_topics_reports_as_before(tmp_path):
    from qc_analysis.report import build_report

    runs = {'rough_plain': make_run(4, estimated=False, time_airborne=None)}
    bag, out = tmp_path / 'plain', tmp_path / 'out'
    write_bag(bag, runs, new_topics=False)
    report = build_report([str(bag)], str(out))
    headings = [line for line in report.markdown.splitlines() if line.startswith('#')]
    assert headings == ['# Quarter-car report', '## Runs', '## Time response', '### z1 [mm]',
                        "### z1' [mm/s]", '### z2 [mm]', "### z2' [mm/s]", '### z1 - z2 [mm]',
                        '## Ride', '## Closed-loop poles [1/s]', '## Plots']
    assert sorted(p.name for p in out.iterdir()) == [
        'poles.png', 'report.md', 'response.csv', 'ride.csv',
        'time_rough_0_02_m_at_2_hz_from_0_05_s.png']
    assert sorted(str(p) for p in report.paths) == sorted(str(p) for p in out.iterdir())
    with open(out / 'ride.csv', newline='') as f:
        (ride,) = csv.DictReader(f)
    assert float(ride['peak_force_n']) == pytest.approx(np.abs(runs['rough_plain']['force']).max(),
                                                        rel=1e-12)


def test_a_run_of_a_law_that_designs_for_the_car_is_named_by_it_not_by_its_unused_gains(
        ros_env, tmp_path):
    # a preview_lq run still records the gains parameter; its force is not -K x
    weights = [712.2472812360742, 4814.346601665569, 4.601535444640281e-06]
    runs = {'rough_feedback': make_run(1, estimated=False, time_airborne=None),
            'rough_preview': {**make_run(2, estimated=False, time_airborne=None),
                              'controller': {'law': 'preview_lq', 'ride_weights': weights}}}
    bag, out = tmp_path / 'laws', tmp_path / 'out'
    write_bag(bag, runs)
    proc = subprocess.run(['ros2', 'run', 'qc_analysis', 'report', str(bag), '-o', str(out),
                           '--quiet', '--no-plots'], env=ros_env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = (out / 'report.md').read_text()
    runs_table, poles = report.split('## Runs')[1], report.split('## Closed-loop poles')[1]
    assert '| rough_preview | ' in runs_table
    assert 'preview_lq, ride_weights = [712.2, 4814, 4.602e-06] |' in runs_table
    assert 'deflection, K = [291.6, 2914, -2.133e+04, -1885] |' in runs_table  # the other run
    assert '- rough_preview: none: its law, preview_lq, is not u = -K x' in poles
    # the state-feedback run's poles are those of its K on the recorded car, computed here
    A, B, _ = state_space(**TABLE1)
    to_deflection = np.array([[1.0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    gains = np.array(json.loads(settings_json('', False))['nodes']['controller']['gains'])
    expected = np.linalg.eigvals(A - B @ gains[None, :] @ to_deflection)
    listed = [complex(text.replace(' ', '')) for text in
              poles.split('- rough_feedback: ')[1].splitlines()[0].split(', ')]
    assert len(listed) == 4
    for pole in expected:
        assert min(abs(pole - other) for other in listed) <= 1e-3 * abs(pole)
