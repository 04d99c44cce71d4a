"""The parameter files in qc_bringup/config (which the main job, the study and sil.launch.py
start the nodes with) hold exactly the nodes' own defaults, and the nodes accept them."""

import ast
import os

import pytest
import yaml

from qc_bringup.run_setup import config_dir
from qc_client.processes import ros_args
from qc_client.sil_client import SilClient
from qc_tuner.results import read_result

NODES = ('road', 'plant', 'controller')
LAUNCH = os.path.join(os.path.dirname(__file__), '..', 'src', 'qc_bringup', 'launch',
                      'sil.launch.py')


def file_parameters(node):
    with open(os.path.join(config_dir(), f'{node}.yaml'), encoding='utf-8') as f:
        content = yaml.safe_load(f)
    assert list(content) == [f'/**/{node}']
    return content[f'/**/{node}']['ros__parameters']


def test_nodes_started_without_the_files_have_exactly_their_values(start_set, ros_node):
    start_set('/plain')
    node, spinner = ros_node
    client = SilClient(node, spinner, '/plain', collect=False)
    client.wait_until_connected(20.0)
    defaults = client.node_settings()
    for name in NODES:
        values = file_parameters(name)
        declared = {k: v for k, v in defaults[name].items()  # rclpy's own two left out
                    if k not in ('use_sim_time', 'start_type_description_service')}
        assert set(values) == set(declared), name
        for key, value in values.items():
            got = declared[key]
            got = got if isinstance(got, (str, bool, int, float)) else list(got)
            assert got == value, (name, key)


def test_the_files_are_taken_and_p_overrides_still_win(start_set, ros_node):
    sil_set = start_set('/configured', plant={'autostart': False, 'dt': 0.002},
                        config_dir=config_dir())
    for n in sil_set.nodes:
        assert os.path.join(config_dir(), f'{n.name}.yaml') in n.process.args
    node, spinner = ros_node
    client = SilClient(node, spinner, '/configured', collect=False)
    client.wait_until_connected(20.0)
    plant = client.get_parameters('plant', ['dt', 'autostart', 'road_preview'])
    assert plant == {'dt': 0.002, 'autostart': False, 'road_preview': 256}
    assert client.run_episode('configured').outcome.value == 'done'


def test_the_tuner_takes_its_file(start_node, tmp_path):
    output = tmp_path / 'tune.yaml'
    tuner = start_node('qc_tuner', 'tuner', ros_args('', {
        'backend': 'offline', 'population': 3, 'iterations': 1, 'output': str(output)},
        [os.path.join(config_dir(), 'tuner.yaml')]))
    assert tuner.process.wait(120) == 0, tuner.log()
    settings = read_result(str(output))['settings']
    values = file_parameters('tuner')
    for key in ('dt', 'duration', 'itse_signal', 'sampler', 'variant', 'seed'):
        assert settings[key] == values[key], key
    # left unset in the file: the paper's for its itse objective
    assert 'state_convention' not in values and settings['state_convention'] == 'absolute'
    assert settings['road']['profile'] == values['road.profile']
    assert settings['population'] == 3  # -p wins over the file


def test_the_launch_file_starts_the_three_nodes_with_the_files():
    """ros2 launch is not on PyPI: on this machine the launch file can only be read, not run."""
    with open(LAUNCH, encoding='utf-8') as f:
        tree = ast.parse(f.read())
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
               and isinstance(n.value, str)}
    assert 'generate_launch_description' in {n.name for n in tree.body
                                             if isinstance(n, ast.FunctionDef)}
    assert {'qc_road', 'road', 'qc_plant', 'plant', 'qc_controller', 'controller', 'qc_bag',
            'record', 'qc_tuner', 'tuner', 'tuner.yaml'} <= strings
    assert {'Node', 'IfCondition', 'LaunchConfiguration'} <= names


@pytest.mark.parametrize('node', NODES + ('tuner',))
def test_every_file_is_plain_yaml_of_one_node(node):
    assert file_parameters(node)
