"""Parameter fuzzing (hypothesis): 200 generated ``ros2 param set``-style requests per node
against a running set. The expected verdict comes from the tests' own rules (ranges, types,
choices written here from the README's parameter table), not from the nodes' code: every bad
request is refused with a reason that names the parameter or its value and what is allowed, the
old value stays; every good one is applied; afterwards the set still runs an episode to the end.
"""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest
from support.environment import isolated_env

from qc_client.processes import SetProcesses
from qc_client.sil_client import SilClient, SilError

EXAMPLES = 200
REL_TOL = 1e-9  # rclpy accepts values this close to a range's edge

# name: (type, low, high) for numbers, (type, choices) for strings
PLANT = {'dt': (float, 1e-5, 0.1), 'duration': (float, 0.0, 1e6),
         'real_time_factor': (float, 0.0, 1000.0), 'input_timeout': (float, 0.01, 3600.0),
         'divergence_limit': (float, 1e-6, 1e9), 'road_preview': (int, 1, 1024),
         'road_force_gain': (float, -1e12, 1e12), 'sprung_mass': (float, -1.0, 1e9),
         'tire_damping': (float, -1.0, 1e9),
         'vehicle': (str, ('table1', 'paper_as_published')),
         'road_input': (str, ('displacement', 'force')), 'autostart': (bool, 'read-only')}
ROAD = {'profile': (str, ('flat', 'pothole', 'bump', 'rough', 'iso8608')),
        'amplitude': (float, -1.0, 1.0), 'start_time': (float, 0.0, 1e6),
        'length': (float, 1e-3, 100.0), 'frequency': (float, 0.0, 1000.0),
        'iso_class': (str, tuple('ABCDEFGH')), 'speed': (float, 0.1, 200.0),
        'seed': (int, 0, 2 ** 31 - 1)}
CONTROLLER = {'gains': (list, 4), 'state_convention': (str, ('absolute', 'deflection')),
              'vehicle': (str, ('table1', 'paper_as_published'))}

ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-2e3, 2e3),
    st.floats(-1.0, 1.0), st.integers(-2 ** 40, 2 ** 40), st.integers(-5, 2000), st.booleans(),
    st.text(max_size=12), st.sampled_from(['table1', 'pothole', 'force', 'C', 'deflection',
                                           'iso8608', 'cobbles', 'K']),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=6),
    st.lists(st.floats(-1e5, 1e5), min_size=4, max_size=4))


def in_range(spec):
    """Values of the right type and range (most still refused by a finer rule)."""
    kind = spec[0]
    if kind is list:
        return st.lists(st.floats(-1e5, 1e5), min_size=spec[1], max_size=spec[1])
    if kind is str:
        return st.sampled_from(spec[1])
    if kind is bool:
        return st.booleans()
    if kind is int:
        return st.integers(spec[1], spec[2])
    return st.one_of(st.floats(spec[1], spec[2]), st.sampled_from([0.001, 0.002, 0.5, 1.0]))


def requests(table):
    return st.sampled_from(sorted(table)).flatmap(
        lambda name: st.tuples(st.just(name), st.one_of(ANY_VALUE, in_range(table[name]))))


def verdict(spec, name, value):
    """True (must be applied), False (must be refused) or None (at a range's edge: either)."""
    kind = spec[0]
    if kind is bool:
        return False  # read-only
    if kind is list:
        return (isinstance(value, list) and len(value) == spec[1]
                and all(isinstance(v, float) and math.isfinite(v) for v in value))
    if kind is str:
        return isinstance(value, str) and value in spec[1]
    if type(value) is not kind:  # rclpy: no int for a double, no bool for an int
        return False
    low, high = spec[1], spec[2]
    if not low <= value <= high:
        near = any(math.isclose(value, edge, rel_tol=REL_TOL) for edge in (low, high))
        return None if kind is float and near else False
    if name.endswith('mass') and value == 0.0:
        return False  # a mass must be > 0 (or negative: the preset's)
    if name == 'dt' and abs(round(value * 1e9) - value * 1e9) > 1e-3:
        return False  # a whole number of nanoseconds
    if name == 'real_time_factor' and 0.0 < value < 0.01:
        return False
    return True


@pytest.fixture(scope='module')
def running_set(tmp_path_factory):
    import rclpy

    from qc_common.spin import make_hot_group, spinner_for

    root = tmp_path_factory.mktemp('fuzz')
    env = isolated_env(root / 'ros_log')
    sil_set = SetProcesses('/fuzz', plant={'autostart': False, 'duration': 0.5},
                           log_dir=str(root), env=env)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('fuzzer', context=context)
    spinner = spinner_for(node, make_hot_group())
    client = SilClient(node, spinner, '/fuzz', collect=False)
    client.wait_until_connected(20.0)
    tally = {}
    yield client, sil_set, tally
    client.close()
    spinner.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)
    sil_set.stop()


def fuzz_one(client, node_name, table, name, value, tally):
    spec = table[name]
    before = client.get_parameters(node_name, [name])[name]
    expected = verdict(spec, name, value)
    try:
        client.set_parameters(node_name, {name: value}, timeout_sec=5.0)
        accepted, reason = True, ''
    except SilError as exc:
        accepted, reason = False, str(exc)
    except (TypeError, ValueError):  # not even a parameter value (e.g. a mixed list)
        return
    after = client.get_parameters(node_name, [name])[name]
    after = list(after) if not isinstance(after, (str, bool, int, float)) else after
    if expected is not None:
        assert accepted == expected, (node_name, name, value, reason)
    if accepted:
        assert after == value or (after != after and value != value), (name, value, after)
    else:
        before = list(before) if not isinstance(before, (str, bool, int, float)) else before
        assert after == before, (name, value, before, after)
        detail = reason.split(': ', 1)[-1]
        assert name in detail or repr(value) in detail or str(value) in detail \
            or 'expected' in detail, reason
    key = (node_name, 'applied' if accepted else 'refused')
    tally[key] = tally.get(key, 0) + 1


def _fuzz(node_name, table):
    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(request=requests(table))
    def run(running_set, request):
        client, _, tally = running_set
        name, value = request
        fuzz_one(client, node_name, table, name, value, tally)
    return run


test_fuzz_plant_parameters = _fuzz('plant', PLANT)
test_fuzz_road_parameters = _fuzz('road', ROAD)
test_fuzz_controller_parameters = _fuzz('controller', CONTROLLER)


def test_after_the_fuzzing_the_set_still_runs_an_episode(running_set):
    client, sil_set, tally = running_set
    print(f'parameter requests: {tally}')  # docs/reliability.md quotes these (pytest -s)
    assert not sil_set.exited()
    for node_name in ('plant', 'road', 'controller'):  # both verdicts were exercised
        assert tally.get((node_name, 'applied'), 0) >= 5, tally
        assert tally.get((node_name, 'refused'), 0) >= 50, tally
    client.set_parameters('plant', {'dt': 0.001, 'duration': 0.5, 'real_time_factor': 0.0,
                                    'divergence_limit': 1e9, 'vehicle': 'table1',
                                    'sprung_mass': -1.0, 'tire_damping': -1.0,
                                    'road_input': 'displacement', 'input_timeout': 5.0})
    client.set_parameters('road', {'profile': 'pothole', 'amplitude': 0.1, 'start_time': 0.1})
    client.set_parameters('controller', {'gains': [0.0] * 4})
    result = client.run_episode('after_fuzz', timeout_sec=60.0)
    assert result.outcome.value == 'done' and result.status.steps == 500
