"""Every package.xml declares exactly what its package imports or starts, and the workspace's
packages depend on each other one way only (contract section 1).

Read from the sources: ``import`` statements, and string constants that name a workspace package
(``start_node('qc_bag', 'record')``, ``Node(package='qc_road')``,
``get_package_share_directory('qc_common')``): what a package starts or whose files it reads.
"""

import ast
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ET

import pytest

SRC = Path(__file__).resolve().parent.parent / 'src'
# the workspace's packages, and the examples of a user's own the same colcon build builds
FOLDERS = {p.parent.name: p.parent for folder in (SRC, SRC.parent / 'examples')
           for p in folder.glob('*/package.xml')}
PACKAGES = sorted(FOLDERS)

# import name -> rosdep key, for what is not a workspace package
ROSDEP_KEYS = {
    'rclpy': 'rclpy', 'std_msgs': 'std_msgs', 'sensor_msgs': 'sensor_msgs',
    'rosgraph_msgs': 'rosgraph_msgs', 'rcl_interfaces': 'rcl_interfaces',
    'builtin_interfaces': 'builtin_interfaces', 'ament_index_python': 'ament_index_python',
    'launch': 'launch', 'launch_ros': 'launch_ros',
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
}
# installed by ./setup.sh from PyPI: rosdep has no key for them
WITHOUT_ROSDEP_KEY = {'control', 'mcap', 'mcap_ros2', 'foxglove', 'threadpoolctl', 'cma',
                      'osqp'}


def _sources(package):
    root = FOLDERS[package]
    return [p for p in root.rglob('*.py') if p.name != 'setup.py']


def _starts_ros2_run(node):
    """True for a literal ``['ros2', 'run', ...]``: the command starts an executable."""
    head = [e.value for e in node.elts[:2] if isinstance(e, ast.Constant)]
    return head == ['ros2', 'run']


def _used(package):
    """(workspace packages used, other rosdep keys used) by the sources of ``package``."""
    workspace, others = set(), set()
    for path in _sources(package):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                if node.value in PACKAGES:
                    workspace.add(node.value)
            elif isinstance(node, (ast.List, ast.Tuple)) and _starts_ros2_run(node):
                others.add('ros2run')
            for name in names:
                top = name.split('.')[0]
                if top in PACKAGES:
                    workspace.add(top)
                elif top in ROSDEP_KEYS:
                    others.add(ROSDEP_KEYS[top])
                elif top not in WITHOUT_ROSDEP_KEY and top not in sys.stdlib_module_names:
                    raise AssertionError(f'{path}: imports {top!r}, which this test cannot map '
                                         'to a rosdep key: add it to ROSDEP_KEYS')
    workspace.discard(package)
    return workspace, others


def _declared(package):
    root = ET.parse(FOLDERS[package] / 'package.xml').getroot()
    tags = ('depend', 'exec_depend', 'build_depend')
    names = {e.text.strip() for tag in tags for e in root.findall(tag)}
    return {n for n in names if n in PACKAGES}, {n for n in names if n not in PACKAGES}


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_declares_exactly_what_the_package_uses(package):
    used_workspace, used_others = _used(package)
    declared_workspace, declared_others = _declared(package)
    assert used_workspace - declared_workspace == set(), 'used but not declared'
    assert declared_workspace - used_workspace == set(), 'declared but not used'
    assert used_others - declared_others == set(), 'used but not declared'
    assert declared_others - used_others == set(), 'declared but not used'


def test_workspace_dependencies_have_no_cycle():
    graph = {package: _declared(package)[0] for package in PACKAGES}
    done, path = set(), []

    def visit(package):
        if package in path:
            raise AssertionError('dependency cycle: '
                                 + ' -> '.join(path[path.index(package):] + [package]))
        if package in done:
            return
        path.append(package)
        for dependency in sorted(graph[package]):
            visit(dependency)
        path.pop()
        done.add(package)

    for package in PACKAGES:
        visit(package)


def test_the_model_is_at_the_bottom_and_ros_free():
    workspace, others = _used('qc_model')
    assert workspace == set()
    assert not others & {'rclpy', 'std_msgs', 'sensor_msgs', 'rosgraph_msgs', 'rcl_interfaces'}
    assert 'qc_model' in _declared('qc_common')[0]


def _entry_points(package):
    text = (FOLDERS[package] / 'setup.py').read_text()
    return set(re.findall(r"'(\w+) = " + package + r"\.", text))


def _started(path):
    """(package, executable) pairs a file starts: ``start_node('pkg', 'exe', ...)``,
    ``Node(package='pkg', executable='exe')`` and ``['ros2', 'run', 'pkg', 'exe', ...]``."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            keywords = {k.arg: k.value.value for k in node.keywords
                        if isinstance(k.value, ast.Constant)}
            if {'package', 'executable'} <= set(keywords):
                yield keywords['package'], keywords['executable']
            name = getattr(node.func, 'id', getattr(node.func, 'attr', ''))
            args = [a.value for a in node.args[:2] if isinstance(a, ast.Constant)]
            if name == 'start_node' and len(args) == 2:
                yield tuple(args)
        elif isinstance(node, (ast.List, ast.Tuple)) and _starts_ros2_run(node):
            args = [e.value for e in node.elts[2:4] if isinstance(e, ast.Constant)]
            if len(args) == 2:
                yield tuple(args)


def test_every_executable_started_by_name_exists():
    root = SRC.parent
    files = [p for p in root.glob('src/*/**/*.py')] + list(root.glob('examples/*/**/*.py')) \
        + list(root.glob('tests/**/*.py')) \
        + list(root.glob('bench/*.py')) + list(root.glob('tools/ros2cli/**/*.py'))
    started = {(pair, path.relative_to(root)) for path in files for pair in _started(path)}
    assert len({pair for pair, _ in started}) >= 8, 'the scan finds what the tree starts'
    for (package, executable), path in sorted(started):
        assert package in PACKAGES, f'{path} starts {package} {executable}: no such package'
        assert executable in _entry_points(package), \
            f'{path} starts {package} {executable}: not an executable of {package}'
