"""The controller's check of the sampled loop and its discrete LQR over DDS, as a user runs
them: a continuous design whose sampled loop at the plant's dt is unstable is warned of in the
controller's log (once for its K and dt) when an episode tells the controller that dt, and
``lqr_design: discrete`` designs the same weights at the dt each episode's start report gives
(``gains`` shows the K: the DARE of the car sampled by the test), with no warning; a design
the controller cannot make is refused in one line at start and refused live."""

import subprocess

import numpy as np
from support.episodes import POTHOLE, connect
from support.refusals import assert_one_line_refusal
from support.sampled import reference_dlqr, reference_radius

from qc_client.sil_client import SilError
from qc_common.episode import Outcome
from qc_model.conventions import StateConvention

DT = 0.004  # the plant's; not its default (0.001), which the controller assumes at first
LARGE = {'lqr_q_diag': [1e8] * 4, 'lqr_r': 1e-10}  # poles beyond what a 4 ms hold follows
PLANT = {'autostart': False, 'dt': DT, 'duration': 0.4}  # the pot-hole at 0.2 s
WARNING = 'is unstable in the sampled loop'


def controller_of(sil_set):
    return next(node for node in sil_set.nodes if node.name == 'controller')


def warnings_at(log, dt):
    """The controller's warnings of an unstable sampled loop at ``dt`` [s]."""
    return [line for line in log.splitlines()
            if WARNING in line and f"the plant's dt {dt:g} s," in line]


def test_an_unstable_sampled_loop_is_warned_of_at_the_plants_dt_until_designed_discrete(
        start_set, ros_node):
    sil_set = start_set(road=POTHOLE, plant=PLANT, controller=LARGE)
    node, spinner = ros_node
    client = connect(ros_node)
    controller = controller_of(sil_set)
    gains = client.get_parameters('controller', ['gains'])['gains']
    assert not warnings_at(controller.log(), DT), 'no episode has told it the dt yet'
    # the issue: stable as designed, the episode diverges as sampled
    assert client.run_episode('continuous').outcome is Outcome.DIVERGED
    assert controller.wait_for_output(f"the plant's dt {DT:g} s,", 20.0, spinner.spin_some), \
        controller.log()[-3000:]
    radius = reference_radius(StateConvention.ABSOLUTE, DT, gains)
    (warning,) = warnings_at(controller.log(), DT)
    assert '[WARN]' in warning and f'spectral radius {radius:.5g} >= 1' in warning
    assert 'lqr_design:=discrete' in warning and 'smaller dt' in warning
    # once per K and dt: another episode of the same says nothing new
    assert client.run_episode('again').outcome is Outcome.DIVERGED
    # the remedy, set live: lqr_design is a design input, designed at the dt now known
    client.set_parameters('controller', {'lqr_design': 'discrete'})
    designed = client.get_parameters('controller', ['gains'])['gains']
    expected = reference_dlqr(StateConvention.ABSOLUTE, DT, LARGE['lqr_q_diag'], LARGE['lqr_r'])
    np.testing.assert_allclose(designed, expected, rtol=1e-6)
    assert client.run_episode('discrete').outcome is Outcome.DONE
    assert len(warnings_at(controller.log(), DT)) == 1, controller.log()[-3000:]


def test_the_discrete_design_is_made_at_the_dt_each_episode_starts_at(start_set, ros_node):
    sil_set = start_set(road=POTHOLE, plant=PLANT,
                        controller={**LARGE, 'lqr_design': 'discrete'})
    node, spinner = ros_node
    client = connect(ros_node)
    controller = controller_of(sil_set)
    # before any start report: designed at the plant's default, and said so
    assert controller.wait_for_output("dlqr for the plant's dt 0.001 s (assumed", 20.0,
                                      spinner.spin_some), controller.log()[-3000:]
    at_default = client.get_parameters('controller', ['gains'])['gains']
    np.testing.assert_allclose(at_default, reference_dlqr(
        StateConvention.ABSOLUTE, 0.001, LARGE['lqr_q_diag'], LARGE['lqr_r']), rtol=1e-6)
    # a design it cannot make is refused naming the value and what is allowed; it runs on
    try:
        client.set_parameters('controller', {'lqr_design': 'exact'})
        raise AssertionError('lqr_design exact was taken')
    except SilError as error:
        assert all(word in error.reason for word in ("'exact'", "'continuous'", "'discrete'"))
    assert client.run_episode('discrete').outcome is Outcome.DONE
    assert controller.wait_for_output(f"dlqr for the plant's dt {DT:g} s", 20.0,
                                      spinner.spin_some), controller.log()[-3000:]
    gains = client.get_parameters('controller', ['gains'])['gains']
    expected = reference_dlqr(StateConvention.ABSOLUTE, DT, LARGE['lqr_q_diag'], LARGE['lqr_r'])
    np.testing.assert_allclose(gains, expected, rtol=1e-6)
    assert reference_radius(StateConvention.ABSOLUTE, DT, gains) < 1.0
    assert client.run_episode('designed').outcome is Outcome.DONE
    assert WARNING not in controller.log(), controller.log()[-3000:]


def test_a_design_it_cannot_make_is_refused_in_one_line_at_start(ros_env):
    proc = subprocess.run(['ros2', 'run', 'qc_controller', 'controller', '--ros-args', '-p',
                           'lqr_design:=exact'], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert_one_line_refusal(proc, 'lqr_design', "'exact'", "'continuous'", "'discrete'")
