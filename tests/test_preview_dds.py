"""Look-ahead and the preview LQ over DDS, as a user runs them: the plant's road_lookahead is the
road's own samples bit for bit, and the controller's law preview_lq answers each step with the
preview LQ of the car the plant announced (its lag fed from actuator_applied), as computed
here and as the tuner's offline backend runs it; bad settings refused with one line at
start."""

from dataclasses import replace
import subprocess

import numpy as np
import pytest
from support.episodes import connect
from support.refusals import assert_one_line_refusal
from support.streams import JointStateStream

from qc_common.episode import Outcome
from qc_controller.preview_lq import design_preview_lq
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.offline import LinearLaw, simulate_law

DT = 0.002
DT_NS = 2_000_000
AHEAD = 25  # steps: lookahead_time 0.05 s
WEIGHTS = [2.0e4, 1.0e5, 1.0e-6]
LAG = 0.01
ROAD = {'profile': 'iso8608', 'iso_class': 'C', 'speed': 20.0, 'seed': 11, 'start_time': 0.0}


def design_car():
    return replace(vehicle_preset('table1'), sprung_mass=350.0)


def test_preview_lq_answers_from_the_road_ahead_of_the_announced_car(start_set, ros_node):
    start_set(road=ROAD,
              plant={'autostart': False, 'dt': DT, 'duration': 0.6, 'sprung_mass': 350.0,
                     'lookahead_time': AHEAD * DT, 'actuator_time_constant': LAG},
              controller={'law': 'preview_lq', 'ride_weights': WEIGHTS})
    lookahead = JointStateStream(ros_node, 'road_lookahead')
    road = JointStateStream(ros_node, 'road_profile')
    applied = JointStateStream(ros_node, 'actuator_applied')
    client = connect(ros_node)
    for stream in (lookahead, road, applied):
        stream.wait_matched()
    result = client.run_episode('preview', timeout_sec=120.0)
    assert result.outcome is Outcome.DONE, result.status
    states = result.status.steps + 1
    lookahead.wait_for(states)
    applied.wait_for(states)
    road.wait_for(states + AHEAD)
    heights = {stamp: msg.position[0] for stamp, msg in road.by_stamp.items()}
    rates = {stamp: msg.velocity[0] for stamp, msg in road.by_stamp.items()}
    design = design_preview_lq(design_car(), DT, WEIGHTS, AHEAD, LAG)
    expected = []
    for k in range(states):
        shown = lookahead.by_stamp[k * DT_NS]
        ahead = [(k + j) * DT_NS for j in range(1, AHEAD + 1)]
        assert tuple(shown.name) == tuple(f'road+{j}' for j in range(1, AHEAD + 1))
        assert tuple(shown.position) == tuple(heights[s] for s in ahead)  # bit for bit
        assert tuple(shown.velocity) == tuple(rates[s] for s in ahead)
        (z1, z2, zr), (v1, v2, _) = result.positions[k], result.velocities[k]
        expected.append(design.force((z1, v1, z2, v2), zr, shown.position,
                                     applied.by_stamp[k * DT_NS].effort[0]))
    assert np.abs(result.force).max() > 10.0  # the road is felt
    np.testing.assert_allclose(result.force, expected, rtol=1e-9,
                               atol=1e-9 * np.abs(result.force).max())
    # the tuner's offline backend runs the same episode: the same states and forces
    spec = EpisodeSpec(vehicle=design_car(), road=RoadProfile(**ROAD), dt=DT, duration=0.6,
                       realistic=RealisticSettings(ActuatorTyreOptions(
                           actuator_time_constant=LAG)))
    offline = simulate_law(spec, LinearLaw.of_preview(spec, [design]))
    np.testing.assert_allclose(offline.force[:, 0], result.force, rtol=1e-9,
                               atol=1e-9 * np.abs(result.force).max())
    received = np.column_stack([result.positions[:, 0], result.velocities[:, 0],
                                result.positions[:, 1], result.velocities[:, 1]])
    np.testing.assert_allclose(offline.states[:, :, 0], received, rtol=1e-9, atol=1e-12)


def run(env, *command):
    return subprocess.run(list(command), env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('executable, argument, names', [
    ('controller', 'law:=mpc_of_mine', ['law', 'mpc_of_mine', 'preview_lq']),
    ('controller', 'ride_weights:=[1.0, -2.0, 1.0]', ['ride_weights', '-2.0', '>= 0']),
    ('controller', 'ride_weights:=[1.0, 2.0]', ['ride_weights', '[1.0, 2.0]']),
    ('plant', 'lookahead_time:=0.5', ['lookahead_time', 'road_preview = 256'])])
def test_a_law_or_look_ahead_it_cannot_use_is_refused_at_start(ros_env, executable, argument,
                                                               names):
    package = f'qc_{executable}'
    proc = run(ros_env, 'ros2', 'run', package, executable, '--ros-args', '-p', argument)
    assert_one_line_refusal(proc, *names)
