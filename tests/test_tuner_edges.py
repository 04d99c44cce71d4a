"""Issue 33, items 14 and 17, as a user meets them: a search box whose width overflows a
double, an episode too long to keep, thousands of ``tune`` entries, and a tuning in which
every candidate diverges (no limit was set, so none is blamed)."""

import re
import subprocess

import pytest
from support.refusals import assert_one_line_refusal

from qc_model.ranges import TUNING_STEPS_MAX
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.parameter_space import ParameterSpace, TuneEntry
from qc_tuner.samplers.pso import PsoSettings


def tuner(env, tmp_path, *parameters, timeout=120):
    args = [a for p in parameters for a in ('-p', p)]
    return subprocess.run(['ros2', 'run', 'qc_tuner', 'tuner', '--ros-args', *args, '-p',
                           f'output:={tmp_path / "out" / "result.yaml"}'],
                          env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize('low, high', [('-1e308', '1e308'), ('-1.7e308', '1.7e308'),
                                       ('-9e307', '9e307')])
def test_a_tune_range_wider_than_a_double_is_refused(low, high):
    with pytest.raises(ValueError, match='HIGH - LOW overflows'):
        TuneEntry.parse(f'/controller:lqr_r:{low}:{high}')
    TuneEntry.parse('/controller:lqr_r:-8e307:8e307')  # wide, but a double
    TuneEntry.parse('/controller:lqr_r:1e-300:1e308:log')  # searched over 608 decades


@pytest.mark.parametrize('width', [1e308, 1.79e308])
def test_a_search_box_wider_than_a_double_is_refused(width):
    with pytest.raises(ValueError, match='upper - lower finite'):
        PsoSettings(lower=(-width, 0.0), upper=(width, 1.0))
    PsoSettings(lower=(-width / 4, 0.0), upper=(width / 4, 1.0))


def test_the_tuner_refuses_overflowing_bounds_in_one_line(ros_env, tmp_path):
    proc = tuner(ros_env, tmp_path, "tune:=['/controller:lqr_r:-1e308:1e308']")
    assert_one_line_refusal(proc, "'/controller:lqr_r:-1e308:1e308'", 'HIGH - LOW overflows')
    proc = tuner(ros_env, tmp_path, 'lower_bounds:=[-1e308,-1e308,-1e308,-1e308]',
                 'upper_bounds:=[1e308,1e308,1e308,1e308]')
    assert_one_line_refusal(proc, 'upper - lower finite', '1e+308')
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('duration, dt', [(10000.0, 1e-5), (2000.0, 0.0009), (30.0, 1e-5)])
def test_an_episode_too_long_to_keep_is_refused_naming_both_values(duration, dt):
    with pytest.raises(ValueError) as refused:
        EpisodeSpec(duration=duration, dt=dt)
    message = str(refused.value)
    assert f'duration = {duration:g} s' in message and f'dt = {dt:g} s' in message, message
    assert f'{TUNING_STEPS_MAX:,}' in message, message


def test_the_longest_episode_kept_is_accepted():
    assert EpisodeSpec(duration=TUNING_STEPS_MAX * 0.001, dt=0.001).steps == TUNING_STEPS_MAX


def test_the_tuner_refuses_a_billion_steps_at_once(ros_env, tmp_path):
    proc = tuner(ros_env, tmp_path, 'duration:=10000.0', 'dt:=0.00001')
    assert_one_line_refusal(proc, 'duration = 10000 s', 'dt = 1e-05 s', '1,000,000,000 steps')
    assert not (tmp_path / 'out').exists()


def test_twenty_thousand_entries_are_checked_for_repeats():
    entries = [f'/controller:p{i}:0:1' for i in range(20_000)]
    assert ParameterSpace.parse(entries).dimensions == 20_000
    with pytest.raises(ValueError, match=r'/controller:p17 more than once'):
        ParameterSpace.parse(entries + ['controller:p17:0:2'])
    with pytest.raises(ValueError, match=r'/controller:w both whole and by index'):
        ParameterSpace.parse(entries + ['/controller:w[3]:0:1', '/controller:w:0:1'])


def test_a_tuning_where_every_candidate_diverges_blames_no_limit(ros_env, tmp_path):
    proc = tuner(ros_env, tmp_path, 'backend:=offline', 'divergence_limit:=1e-6',
                 'population:=4', 'iterations:=2', 'duration:=0.5')
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert 'no candidate had a finite cost on road pothole' in last, last
    assert 'divergence_limit = 1e-06' in last and 'limits' not in last, last
    assert (tmp_path / 'out' / 'result.yaml').exists()  # the tuning, for a look


# 13. "within 29.999998340000047 s": a computed time printed as a raw float
def test_the_tuners_messages_write_numbers_as_a_person_does(ros_env, tmp_path):
    proc = tuner(ros_env, tmp_path, 'connect_timeout:=1.5', "workers:=['/nobody_here']")
    assert proc.returncode == 1, proc.stderr[-2000:]
    last = proc.stderr.strip().splitlines()[-1]
    assert 'within 1.5 s' in last, last
    said = re.sub(r'^\[\w+\] \[[0-9.]+\] ', '', proc.stderr, flags=re.M)  # the log's stamps
    assert not re.search(r'\d\.\d{7,}', said), said[-2000:]


# 3. a design unstable in the loop sampled at the plant's dt, with no warning
@pytest.mark.parametrize('dt, unstable', [(0.05, True), (0.004, False)])
def test_the_summary_warns_of_designs_unstable_as_sampled(ros_env, tmp_path, dt, unstable):
    proc = tuner(ros_env, tmp_path, 'backend:=offline', 'population:=4', 'iterations:=2',
                 'duration:=0.5', f'dt:={dt}')
    assert proc.returncode == 0, proc.stderr[-2000:]
    warned = re.findall(r'warning: (\w+) \[[^]]*\] is unstable in the loop sampled at '
                        rf'dt {dt:g} s \(spectral radius ([0-9.]+) >= 1\)', proc.stderr)
    assert bool(warned) == unstable, proc.stderr[-2000:]
    assert all(float(radius) >= 1 for _, radius in warned)
    if unstable:  # the paper's continuous LQR (Q = 1000 I, R = 1e-4) cannot follow 50 ms
        assert {'lqr_absolute', 'lqr_deflection'} <= {name for name, _ in warned}, warned
