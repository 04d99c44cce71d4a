"""A parameter given at start that the node does not declare, as a user mistypes it: a ``-p``
override (plain or ``NODE:NAME``) or an entry of a ``--params-file`` for that very node (by its
name, a pattern ending in it, its remapped name and namespace) exits 2 with one line naming it
and the closest declared name; rclpy's own parameters and entries for every node (``/**``)
stay allowed, and so does an entry for another node."""

import subprocess

import pytest
from support.refusals import assert_one_line_refusal

from qc_common.overrides import given_parameters, node_identity


def run(env, *command):
    return subprocess.run(list(command), env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('package, executable, override, words', [
    ('qc_tuner', 'tuner', 'populaton:=6', ["'populaton'", "did you mean 'population'"]),
    ('qc_tuner', 'tuner', 'road.amplitde:=0.1', ["'road.amplitde'", "'road.amplitude'"]),
    ('qc_plant', 'plant', 'dtt:=0.001', ["'dtt'", "did you mean 'dt'", 'qc_plant plant --help']),
    ('qc_controller', 'controller', 'controller:gainz:=[1.0]', ["'gainz'", "'gains'"]),
    ('qc_road', 'road', 'profil:=bump', ["'profil'", "'profile'"]),
    ('qc_live', 'live', 'prt:=1', ["'prt'", "'port'"])])
def test_a_misspelt_override_is_refused_naming_the_closest(ros_env, package, executable,
                                                           override, words):
    proc = run(ros_env, 'ros2', 'run', package, executable, '--ros-args', '-p', override)
    assert_one_line_refusal(proc, 'is not a parameter of', *words)


def test_a_misspelt_entry_of_a_parameter_file_for_the_node_is_refused(ros_env, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('/w0/controller:\n  ros__parameters:\n    state_conventon: absolute\n')
    proc = run(ros_env, 'ros2', 'run', 'qc_controller', 'controller', '--ros-args', '-r',
               '__ns:=/w0', '--params-file', str(params))
    assert_one_line_refusal(proc, "'state_conventon'", str(params), '/w0/controller',
                            "'state_convention'")


def test_shared_entries_and_rclpys_own_parameters_are_taken(start_node, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    anything_for_all: 1\n'
                      '/**/plant:\n  ros__parameters:\n    duration: 2.5\n'
                      '/**/road:\n  ros__parameters:\n    not_the_plants: 1\n')
    plant = start_node('qc_plant', 'plant', ['--ros-args', '--params-file', str(params),
                                             '-p', 'use_sim_time:=false', '-p',
                                             'road:profile:=bump'])
    assert plant.wait_for_output('plant ready', 30.0), plant.log()
    assert 'duration 2.5 s' in plant.log()


def test_what_rcl_would_give_the_node_is_read_from_the_arguments(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters: {a: 1}\n'
                      '/**/plant:\n  ros__parameters: {b: 1, c: {d: 2}}\n'
                      '/ns/plant:\n  ros__parameters: {e: 1}\n'
                      '/other/plant:\n  ros__parameters: {f: 1}\n'
                      'plant:\n  ros__parameters: {g: 1}\n'
                      '/ns/*:\n  ros__parameters: {h: 1}\n')
    argv = ['plant', 'x', '--ros-args', '-r', '__ns:=/ns', '-p', 'i:=1', '-p', 'road:j:=1',
            '-p', 'plant:k:=1', '--params-file', str(params), '--', '-p', 'l:=1']
    name, fqn = node_identity(argv, 'plant')
    assert (name, fqn) == ('plant', '/ns/plant')
    assert [p for p, _ in given_parameters(argv, name, fqn)] == ['i', 'k', 'b', 'c.d', 'e', 'g']
    assert node_identity(['p', '--ros-args', '-r', '__node:=car', '-r', 'ns'], 'plant') \
        == ('car', '/car')
