"""Time-response figures against python-control's step_info on the same systems."""

import control
import numpy as np
import pytest

from qc_analysis.response_metrics import response_metrics


@pytest.mark.parametrize('zeta, wn', [(0.3, 5.0), (0.7, 2.0), (1.5, 3.0)])
def test_step_figures_match_step_info(zeta, wn):
    system = control.tf([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2])
    t = np.linspace(0.0, 20.0, 200001)
    response = control.step_response(system, t)
    y = np.ravel(response.outputs)
    info = control.step_info(system, T=t, SettlingTimeThreshold=0.02,
                             RiseTimeLimits=(0.1, 0.9))
    m = response_metrics(t, y)
    assert m.rise_time_10_90 == pytest.approx(info['RiseTime'], abs=2e-4)
    assert m.settling_time == pytest.approx(info['SettlingTime'], abs=2e-3)
    assert m.peak == pytest.approx(info['Peak'], rel=1e-6)
    assert m.peak_time == pytest.approx(info['PeakTime'], abs=2e-4)
    assert m.final_value == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize('zeta, wn', [(0.3, 5.0), (0.7, 2.0)])
def test_full_rise_time_is_the_first_reach_of_the_final_value(zeta, wn):
    # underdamped second order: y = 1 first at t = (pi - arccos(zeta)) / (wn sqrt(1 - zeta^2))
    system = control.tf([wn ** 2], [1.0, 2 * zeta * wn, wn ** 2])
    t = np.linspace(0.0, 30.0, 300001)
    y = np.ravel(control.step_response(system, t).outputs)
    expected = (np.pi - np.arccos(zeta)) / (wn * np.sqrt(1.0 - zeta ** 2))
    assert response_metrics(t, y).rise_time_0_100 == pytest.approx(expected, abs=2e-4)
    shifted = response_metrics(t + 0.5, y, onset=0.5)
    assert shifted.rise_time_0_100 == pytest.approx(expected, abs=2e-4)


def test_onset_shifts_times_and_a_pulse_has_no_rise_time():
    t = np.linspace(0.0, 10.0, 10001)
    pulse = np.where((t >= 1.0) & (t < 2.0), np.sin(np.pi * (t - 1.0)), 0.0) * np.exp(-t)
    m = response_metrics(t, pulse, onset=1.0)
    assert np.isnan(m.rise_time_10_90) and np.isnan(m.rise_time_0_100)
    assert m.peak_time == pytest.approx(t[np.argmax(pulse)] - 1.0)
    assert 0.0 < m.settling_time < 1.0
    sine = np.sin(2 * np.pi * t)
    m = response_metrics(t, sine, settles=False)
    assert np.isnan(m.settling_time) and m.peak == pytest.approx(1.0, abs=1e-6)


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match='same length'):
        response_metrics([0.0, 1.0], [1.0, 2.0, 3.0])
