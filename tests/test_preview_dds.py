"""Look-ahead and the preview LQ over DDS, as a user runs them: the plant's road_lookahead is the
road's own samples bit for bit, and the controller's law preview_lq answers each step with the
preview LQ of the car the plant announced (its lag fed from actuator_applied), as computed
here and as the tuner's offline backend runs it; bad settings refused with one line at
start; the controller reports on episode_status the steps its law answered and those the
MPC left to the preview LQ."""

from dataclasses import replace
import subprocess

import numpy as np
import pytest
from support.episodes import connect
from support.refusals import assert_one_line_refusal
from support.streams import JointStateStream

from qc_common.episode import Outcome
from qc_controller.mpc import MpcLaw, MpcLimits
from qc_controller.preview_lq import design_preview_lq
from qc_model.exact_step import ActuatorTyreOptions
from qc_model.vehicle import vehicle_preset
from qc_road.profiles import RoadProfile
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.linear_law import LinearLaw
from qc_tuner.offline import simulate_law

DT = 0.002
DT_NS = 2_000_000
AHEAD = 25  # steps: lookahead_time 0.05 s
WEIGHTS = [2.0e4, 1.0e5, 1.0e-6]
LAG = 0.01
ROAD = {'profile': 'iso8608', 'iso_class': 'C', 'speed': 20.0, 'seed': 11, 'start_time': 0.0}


def run_episode(ros_node, name, topics):
    """(client, the episode's result, a stream of each of ``topics`` holding its states')."""
    streams = [JointStateStream(ros_node, topic) for topic in topics]
    client = connect(ros_node)
    for stream in streams:
        stream.wait_matched()
    result = client.run_episode(name, timeout_sec=300.0)
    assert result.outcome is Outcome.DONE, result.status
    for stream in streams[:2]:  # the look-ahead and the applied force: one per state
        stream.wait_for(result.status.steps + 1)
    return client, result, streams


def design_car():
    return replace(vehicle_preset('table1'), sprung_mass=350.0)


def test_preview_lq_answers_from_the_road_ahead_of_the_announced_car(start_set, ros_node):
    start_set(road=ROAD,
              plant={'autostart': False, 'dt': DT, 'duration': 0.6, 'sprung_mass': 350.0,
                     'lookahead_time': AHEAD * DT, 'actuator_time_constant': LAG},
              controller={'law': 'preview_lq', 'ride_weights': WEIGHTS})
    client, result, (lookahead, applied, road) = run_episode(
        ros_node, 'preview', ('road_lookahead', 'actuator_applied', 'road_profile'))
    states = result.status.steps + 1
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
    # weights and law changed while it runs: the next episode is designed with them
    other = [5.0e3, 2.0e4, 1.0e-5]
    client.set_parameters('controller', {'ride_weights': other})
    again = client.run_episode('reweighted', timeout_sec=120.0)
    assert again.outcome is Outcome.DONE, again.status
    redesigned = simulate_law(spec, LinearLaw.of_preview(spec, [design_preview_lq(
        design_car(), DT, other, AHEAD, LAG)]))
    np.testing.assert_allclose(again.force, redesigned.force[:, 0], rtol=1e-9,
                               atol=1e-9 * np.abs(again.force).max())
    client.set_parameters('controller', {'law': 'state_feedback', 'gains': [0.0] * 4})
    passive = client.run_episode('passive', timeout_sec=120.0)
    assert passive.outcome is Outcome.DONE and not np.any(passive.force)


def run(env, *command):
    return subprocess.run(list(command), env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('executable, argument, names', [
    ('controller', 'law:=mpc_of_mine', ['law', 'mpc_of_mine', 'preview_lq', 'mpc']),
    ('controller', 'mpc_horizon:=0', ['mpc_horizon', '0']),
    ('controller', 'ride_weights:=[1.0, -2.0, 1.0]', ['ride_weights', '-2.0', '>= 0']),
    ('controller', 'ride_weights:=[1.0, 2.0]', ['ride_weights', '[1.0, 2.0]']),
    ('plant', 'lookahead_time:=0.5', ['lookahead_time', 'road_preview = 256'])])
def test_a_law_or_look_ahead_it_cannot_use_is_refused_at_start(ros_env, executable, argument,
                                                               names):
    package = f'qc_{executable}'
    proc = run(ros_env, 'ros2', 'run', package, executable, '--ros-args', '-p', argument)
    assert_one_line_refusal(proc, *names)


def test_mpc_keeps_a_deep_pot_hole_within_the_travel_limit_over_dds(start_set, ros_node):
    dt, ahead = 0.004, 50
    weights = [712.0, 4814.0, 4.6e-6]
    start_set(road={'profile': 'pothole', 'amplitude': 0.12, 'start_time': 0.5},
              plant={'autostart': False, 'dt': dt, 'duration': 2.0, 'force_limit': 2000.0,
                     'actuator_time_constant': LAG, 'tire_lift_off': True,
                     'lookahead_time': ahead * dt},
              controller={'law': 'mpc', 'ride_weights': weights, 'mpc_horizon': ahead,
                          'mpc_travel_limit': 0.15})
    _, result, (lookahead, applied) = run_episode(ros_node, 'mpc',
                                                  ('road_lookahead', 'actuator_applied'))
    states = result.status.steps + 1
    travel = np.abs(result.positions[:, 0] - result.positions[:, 1])
    assert travel.max() <= 0.15 and np.abs(result.force).max() <= 2000.0 * (1 + 1e-3)
    # the same plan, step by step, from what the plant sent: the controller's answers
    law = MpcLaw(vehicle_preset('table1'), dt, weights, ahead, ahead, LAG,
                 MpcLimits(2000.0, 0.15, True))
    replayed = []
    for k in range(states):
        (z1, z2, zr), (v1, v2, _) = result.positions[k], result.velocities[k]
        replayed.append(law.force((z1, v1, z2, v2), zr,
                                  lookahead.by_stamp[k * round(dt * 1e9)].position,
                                  applied.by_stamp[k * round(dt * 1e9)].effort[0]))
    np.testing.assert_allclose(result.force, replayed, rtol=1e-9, atol=1e-6)


def test_the_controller_reports_on_episode_status_the_steps_the_mpc_left_to_preview_lq(
        start_set, ros_node):
    """The law's own report after the plant's end report: every step answered, and with a
    time limit no solve can meet, every one by the preview LQ."""
    dt, ahead = 0.004, 10
    start_set(plant={'autostart': False, 'dt': dt, 'duration': 0.2, 'force_limit': 2000.0,
                     'actuator_time_constant': LAG, 'lookahead_time': ahead * dt},
              controller={'law': 'mpc', 'ride_weights': WEIGHTS, 'mpc_horizon': ahead})
    reports = StatusReports(ros_node)
    client = connect(ros_node)
    reports.wait_matched(2)  # the plant's and the controller's
    result = client.run_episode('on time', timeout_sec=120.0)
    assert result.outcome is Outcome.DONE, result.status
    on_time = reports.wait_for_law_report('on time')
    assert (on_time.law, on_time.steps, on_time.fallbacks) == ('mpc', result.status.states, 0)
    client.set_parameters('controller', {'mpc_time_limit': 1e-9})
    _, result, (lookahead, applied) = run_episode(ros_node, 'late',
                                                  ('road_lookahead', 'actuator_applied'))
    late = reports.wait_for_law_report('late')
    assert late.steps == late.fallbacks == result.status.states
    assert late.episode_id != on_time.episode_id
    # every force then is the preview LQ's, from what the plant sent
    design = design_preview_lq(vehicle_preset('table1'), dt, WEIGHTS, ahead, LAG)
    stamps = [k * round(dt * 1e9) for k in range(result.status.states)]
    replayed = [design.force((z1, v1, z2, v2), zr, lookahead.by_stamp[t].position,
                             applied.by_stamp[t].effort[0])
                for ((z1, z2, zr), (v1, v2, _)), t in zip(
                    zip(result.positions, result.velocities), stamps)]
    np.testing.assert_allclose(result.force, replayed, rtol=1e-9, atol=1e-6)


class StatusReports:
    """The law reports on ``episode_status``, as a user's node reads them."""

    def __init__(self, ros_node):
        from std_msgs.msg import String

        from qc_common.qos import STATUS_PUBLISHER_QOS

        self.node, self.spinner = ros_node
        self.reports = []
        self.subscription = self.node.create_subscription(
            String, 'episode_status', self._on_status, STATUS_PUBLISHER_QOS)

    def _on_status(self, msg):
        from qc_common.episode import LawReport, parse_status

        status = parse_status(msg.data)
        if isinstance(status, LawReport):
            self.reports.append(status)

    def wait_matched(self, publishers):
        assert self.spinner.spin_until(
            lambda: self.subscription.get_publisher_count() >= publishers, 10.0)

    def wait_for_law_report(self, episode):
        def found():
            return next((r for r in self.reports if r.episode == episode), None)
        assert self.spinner.spin_until(lambda: found() is not None, 20.0), self.reports
        return found()
