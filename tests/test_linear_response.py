"""The linear view (``qc_analysis.linear_response``) against what it claims to predict: the RMS
figures of a long time-domain run on the product's ISO 8608 road, simulated here with the
independent reference model (``support.reference_model``) and Wk filter (``support.ride``),
and the low-frequency and resonance behaviour the car's physics dictates."""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.linalg import expm
from support.reference_model import GRAVITY, TABLE1, state_space
from support.ride import body_acceleration, iso_wk

from qc_analysis import linear_response
from qc_controller.lqr import lqr_gains
from qc_model.conventions import StateConvention
from qc_model.vehicle import vehicle_preset
from qc_road import iso8608

VEHICLE = vehicle_preset('table1')
ISO_CLASS, SPEED, SEED = 'C', 20.0, 11
DT, DURATION, TRANSIENT = 1e-3, 600.0, 5.0  # [s]
LQR = {c: lqr_gains(VEHICLE, [1000.0] * 4, 1e-4, c) for c in StateConvention}
DESIGNS = {
    'passive-absolute': ([0.0] * 4, 'absolute'),
    'passive-deflection': ([0.0] * 4, 'deflection'),
    'lqr-absolute': (LQR[StateConvention.ABSOLUTE], 'absolute'),
    'lqr-deflection': (LQR[StateConvention.DEFLECTION], 'deflection'),
}


def simulate(A, B, C, D, inputs, dt):
    """Outputs at the samples of ``x' = A x + B u, y = C x + D u`` from rest, with ``u`` linear
    between samples, exactly: ``x_{k+1} = Phi x_k + G0 u_k + G1 u_{k+1}`` from one matrix
    exponential, run mode by mode through lfilter (scipy's lsim does the same step in a Python
    loop, 6 s per 600 000 samples)."""
    n, m = B.shape
    M = np.zeros((n + 2 * m, n + 2 * m))
    M[:n, :n], M[:n, n:n + m], M[n:n + m, n + m:] = A * dt, B * dt, np.eye(m)
    F = expm(M)  # blocks: e^{A dt}, the response to u_k held, to the slope u_{k+1} - u_k
    phi, g_held, g_slope = F[:n, :n], F[:n, n:n + m], F[:n, n + m:]
    u = np.asarray(inputs, dtype=float).reshape(len(inputs), m)
    # xi_k = x_k - G1 u_k obeys xi_{k+1} = Phi xi_k + (Phi G1 + G0) u_k: a plain recursion
    lam, V = np.linalg.eig(phi)
    V_inv = np.linalg.inv(V)
    drive = u @ (V_inv @ (phi @ g_slope + g_held - g_slope)).T
    q0 = V_inv @ (-g_slope @ u[0])
    powers = np.arange(len(u))
    q = np.column_stack([signal.lfilter([0.0, 1.0], [1.0, -lam[i]], drive[:, i])
                         + q0[i] * lam[i] ** powers for i in range(n)])
    return (q @ (C @ V).T).real + u @ (C @ g_slope + D).T


def generator_road(time, block=4000):
    """Height [m] and rate [m/s] at ``time`` (uniform, from 0) of the product's road of class
    ISO_CLASS, seed SEED at SPEED: the generator's own components summed blockwise with
    cos(a + b) = cos a cos b - sin a sin b, so the sum is two BLAS products per block (the
    generator's direct evaluation takes a minute for 600 000 samples)."""
    n, amplitude, phase = iso8608.road_components(ISO_CLASS, SEED, *iso8608.BAND)
    omega = 2.0 * math.pi * n * SPEED
    dt = time[1] - time[0]
    inner = np.outer(np.arange(block) * dt, omega)
    cos_in, sin_in = np.cos(inner), np.sin(inner)
    start = np.outer(time[::block], omega) + phase  # (blocks, components)
    cos_0, sin_0 = amplitude * np.cos(start), amplitude * np.sin(start)
    height = cos_in @ cos_0.T - sin_in @ sin_0.T
    rate = -(sin_in @ (omega * cos_0).T + cos_in @ (omega * sin_0).T)
    return height.T.ravel()[:time.size], rate.T.ravel()[:time.size]


@pytest.fixture(scope='module')
def road():
    time = np.arange(round(DURATION / DT) + 1) * DT
    return (time, *generator_road(time))


def reference_loop(gains, convention):
    """Closed loop of the reference model, inputs [zr, zr'], outputs the state; and the force
    as a function of the state and road height."""
    A, B, E = state_space(**TABLE1)
    K = np.asarray(gains, dtype=float)
    if convention == 'absolute':
        def force(x, zr):
            return -(x @ K)
    else:
        def force(x, zr):
            return -(K[0] * (x[:, 0] - x[:, 2]) + K[1] * x[:, 1] + K[2] * (x[:, 2] - zr)
                     + K[3] * x[:, 3])
    # linear in (x, zr): read its matrices off the force of unit states and road
    K_x = -force(np.eye(4), np.zeros(4))
    k_road = force(np.zeros((1, 4)), np.ones(1))[0]
    A_cl = A - B @ K_x.reshape(1, 4)
    E_cl = E + B @ np.array([[k_road, 0.0]])
    return A_cl, E_cl, force


def time_domain_ride(road, gains, convention):
    time, height, rate = road
    A_cl, E_cl, force = reference_loop(gains, convention)
    x = simulate(A_cl, E_cl, np.eye(4), np.zeros((4, 2)), np.column_stack([height, rate]), DT)
    u = force(x, height)
    acceleration = body_acceleration(x[:, [0, 2]], x[:, [1, 3]], u)
    wk = iso_wk()
    weighted = simulate(*signal.tf2ss(wk.num, wk.den), acceleration, DT)[:, 0]
    tyre_load = -(TABLE1['k2'] * (x[:, 2] - height) + TABLE1['b2'] * (x[:, 3] - rate))
    kept = time >= TRANSIENT

    def rms(values):
        return float(np.sqrt(np.mean(values[kept] ** 2)))

    return {'wk_rms': rms(weighted), 'travel_rms': rms(x[:, 0] - x[:, 2]),
            'tyre_load_rms_ratio': rms(tyre_load) / ((TABLE1['m1'] + TABLE1['m2']) * GRAVITY)}


def test_the_blockwise_road_is_the_generators_road(road):
    time, height, rate = road
    components = iso8608.road_components(ISO_CLASS, SEED, *iso8608.BAND)
    for part in (slice(0, 3000), slice(-3000, None)):
        direct, slope = iso8608.road_height(components, time[part] * SPEED)
        assert np.allclose(height[part], direct, rtol=0, atol=1e-9)
        assert np.allclose(rate[part], slope * SPEED, rtol=0, atol=1e-7)


def test_the_simulation_is_scipys_lsim(road):
    time, height, rate = road
    part = slice(0, 5000)
    A_cl, E_cl, _ = reference_loop(*DESIGNS['lqr-deflection'])
    inputs = np.column_stack([height[part], rate[part]])
    ours = simulate(A_cl, E_cl, np.eye(4), np.zeros((4, 2)), inputs, DT)
    _, _, states = signal.lsim((A_cl, E_cl, np.eye(4), np.zeros((4, 2))), inputs, time[part])
    assert np.allclose(ours, states, rtol=0, atol=1e-9 * np.max(np.abs(states)))


@pytest.mark.parametrize('design', DESIGNS)
def test_expected_ride_is_a_600_s_runs_rms(road, design):
    gains, convention = DESIGNS[design]
    expected = linear_response.expected_ride(VEHICLE, gains, convention, ISO_CLASS, SPEED)
    measured = time_domain_ride(road, gains, convention)
    for name, value in measured.items():
        assert expected[name] == pytest.approx(value, rel=0.03), (name, expected, measured)


def test_enough_points_for_half_a_percent():
    for gains, convention in DESIGNS.values():
        coarse = linear_response.expected_ride(VEHICLE, gains, convention, 'C', SPEED)
        fine = linear_response.expected_ride(VEHICLE, gains, convention, 'C', SPEED,
                                             points=20_000)
        assert coarse == pytest.approx(fine, rel=0.005)


@pytest.mark.parametrize('design', DESIGNS)
def test_transmissibility_is_the_state_spaces_response_to_height_and_its_rate(design):
    f = np.geomspace(0.1, 30.0, 50)
    system = linear_response.closed_loop(VEHICLE, *DESIGNS[design])
    response = system(2j * math.pi * f, squeeze=False)  # python-control's own evaluation
    h = linear_response.transmissibility(VEHICLE, *DESIGNS[design], f)
    for i, name in enumerate(linear_response.OUTPUTS):
        expected = np.abs(response[i, 0] + 2j * math.pi * f * response[i, 1])
        assert np.allclose(h[name], expected, rtol=1e-9, atol=0), name


@pytest.mark.parametrize('design', ['passive-absolute', 'lqr-deflection'])
def test_slowly_the_car_rides_the_road_as_a_rigid_body(design):
    # At 0.01 Hz the car follows the road: z1'' = -w^2 zr, the spring carries the body's
    # inertia (travel = m1 w^2 zr / k1) and the tyre load changes by (m1 + m2) z1''.
    f = 0.01
    w2 = (2.0 * math.pi * f) ** 2
    h = linear_response.transmissibility(VEHICLE, *DESIGNS[design], [f])
    assert h['body_acceleration'][0] == pytest.approx(w2, rel=0.01)
    if design.startswith('passive'):
        assert h['travel'][0] == pytest.approx(TABLE1['m1'] * w2 / TABLE1['k1'], rel=0.01)
        assert h['tyre_load'][0] == pytest.approx(w2 / GRAVITY, rel=0.01)


def test_passive_body_acceleration_peaks_at_the_body_resonance():
    m1, k1, k2 = TABLE1['m1'], TABLE1['k1'], TABLE1['k2']
    natural = math.sqrt(k1 * k2 / (k1 + k2) / m1) / (2.0 * math.pi)
    f = np.geomspace(0.3, 4.0, 2000)  # below the wheel hop (~9 Hz)
    h = linear_response.transmissibility(VEHICLE, [0.0] * 4, 'absolute', f)
    peak = int(np.argmax(h['body_acceleration']))
    assert 0 < peak < f.size - 1, 'no peak inside the band'
    assert f[peak] == pytest.approx(natural, rel=0.2)


def test_a_wider_band_gives_the_square_root_of_speed():
    # Gd ~ n^-2 seen at speed v is Gd(n0) n0^2 v / f^2: over a band wide enough to hold the
    # whole weighted response, the variance is proportional to v.
    rms = linear_response.expected_vs_speed(VEHICLE, [0.0] * 4, 'absolute', 'C', [5.0, 20.0],
                                            band=(1e-4, 1e3))
    assert rms[1] / rms[0] == pytest.approx(2.0, rel=0.005)


def test_an_unstable_closed_loop_is_refused():
    gains = [0.0, -5000.0, 0.0, 0.0]  # u = +5000 z1': negative damping beyond the damper's
    A, B, _ = state_space(**TABLE1)
    assert np.max(np.linalg.eigvals(A - B @ np.reshape(gains, (1, 4))).real) > 0
    with pytest.raises(ValueError, match='unstable'):
        linear_response.expected_ride(VEHICLE, gains, 'absolute', 'C', SPEED)
    with pytest.raises(ValueError, match='unstable'):
        linear_response.transmissibility(VEHICLE, gains, 'absolute', [1.0])


def test_plot_linear_view_writes_a_png(tmp_path):
    path = tmp_path / 'linear_view.png'
    designs = {'passive': DESIGNS['passive-absolute'],
               'LQR (deflection)': (LQR[StateConvention.DEFLECTION],
                                    StateConvention.DEFLECTION)}
    assert linear_response.plot_linear_view(path, designs, VEHICLE,
                                            speeds=np.linspace(5, 40, 4)) == path
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert path.stat().st_size > 10_000
