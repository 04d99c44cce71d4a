"""ISO 8608 random roads: the generated road's PSD against the class target, band by band
(scipy's periodogram of the sampled road, not the generator's own amplitudes), and seeds."""

import numpy as np
import pytest
from scipy.signal import periodogram

from qc_road import iso8608
from qc_road.profiles import RoadProfile

SPEED = 20.0
DX = 0.1  # [m]: 10 samples per metre, far above the band's 2.83 cycles/m


def sampled(profile, length=2000.0):
    distance = np.arange(0.0, length, DX)
    height, rate = profile.sample(distance / profile.speed)
    return distance, height, rate


@pytest.mark.parametrize('iso_class', ['A', 'C', 'H'])
def test_generated_psd_matches_the_class_in_every_octave_band(iso_class):
    road = RoadProfile('iso8608', start_time=0.0, iso_class=iso_class, speed=SPEED, seed=3)
    _, height, _ = sampled(road)
    n, psd = periodogram(height, fs=1.0 / DX, window='hann')
    dn = n[1] - n[0]
    low, high = iso8608.BAND
    g0 = {'A': 16e-6, 'C': 256e-6, 'H': 262144e-6}[iso_class]  # ISO 8608 Table 1
    bands = 0
    while low * 2 <= high * 1.01:
        in_band = (n >= low) & (n < 2 * low)
        target = g0 * iso8608.N0 ** 2 * (1 / low - 1 / (2 * low))  # integral of Gd(n) dn
        assert psd[in_band].sum() * dn == pytest.approx(target, rel=0.15), (iso_class, low)
        low, bands = 2 * low, bands + 1
    assert bands == 8


def test_the_rate_is_the_heights_derivative_in_time():
    road = RoadProfile('iso8608', start_time=0.5, speed=SPEED, seed=4)
    t = np.linspace(0.0, 3.0, 30001)
    height, rate = road.sample(t)
    assert height[t < 0.5].max() == 0.0 == abs(height[t < 0.5]).max()
    np.testing.assert_allclose(np.gradient(height, t)[5100:-10], rate[5100:-10],
                               atol=1e-3 * np.abs(rate).max())


def test_same_seed_same_road_other_seed_other_road():
    a = sampled(RoadProfile('iso8608', seed=7), 200.0)[1]
    b = sampled(RoadProfile('iso8608', seed=7), 200.0)[1]
    c = sampled(RoadProfile('iso8608', seed=8), 200.0)[1]
    np.testing.assert_array_equal(a, b)
    assert np.corrcoef(a, c)[0, 1] < 0.5
    # the same on every machine: numpy's PCG64 stream for seed 7 is fixed
    phase = iso8608.road_components('C', 7, *iso8608.BAND)[2][0]
    assert phase == pytest.approx(2 * np.pi * np.random.Generator(np.random.PCG64(7)).random())


@pytest.mark.parametrize('values, reason', [
    ({'iso_class': 'Z'}, "iso_class = 'Z' is not allowed"),
    ({'speed': 0.0}, 'speed = 0.0 m/s must be > 0'),
    ({'seed': -1}, 'seed = -1'),
    ({'spatial_frequency_min': 3.0}, 'must have 0 < min < max')])
def test_bad_iso8608_settings_are_refused_naming_the_value(values, reason):
    with pytest.raises(ValueError, match=reason):
        RoadProfile('iso8608', **values)
