"""The tuner's ``tune`` entries (ROS-free): their form, what each refusal names, the search
space they make and the parameter requests a position stands for."""

import math

import pytest

from qc_tuner.parameter_space import ParameterSpace, TuneEntry, parameter_problem
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.study import TUNE, TuningSettings


def test_an_entry_names_node_parameter_index_bounds_and_scale():
    entry = TuneEntry.parse('/controller:lqr_q_diag[1]:1e-2:1e8:log')
    assert (entry.node, entry.parameter, entry.index, entry.low, entry.high, entry.log) == (
        'controller', 'lqr_q_diag', 1, 0.01, 1e8, True)
    assert entry.key == '/controller:lqr_q_diag[1]'
    plain = TuneEntry.parse('my_ctrl:c_sky:0:1e5')
    assert (plain.node, plain.index, plain.log) == ('my_ctrl', None, False)


@pytest.mark.parametrize('text, words', [
    ('/controller:lqr_r', ['NODE:PARAM[INDEX]:LOW:HIGH']),
    ('/controller:lqr_r:1:1', ['LOW 1 must be below HIGH 1']),
    ('/controller:lqr_r:5:1', ['LOW 5 must be below HIGH 1']),
    ('/controller:lqr_r:0:1e-2:log', ['log scale needs LOW > 0', '0']),
    ('/controller:lqr_r:-1:1:log', ['log scale needs LOW > 0', '-1']),
    ('/controller:lqr_r:a:1', ['LOW and HIGH must be numbers']),
    ('/controller:lqr_r:0:inf', ['both finite']),
    ('/controller:gains[x]:0:1', ['NODE:PARAM[INDEX]:LOW:HIGH']),
    (':gains:0:1', ['NODE:PARAM[INDEX]:LOW:HIGH']),
])
def test_a_bad_entry_is_refused_naming_it(text, words):
    with pytest.raises(ValueError) as refused:
        TuneEntry.parse(text)
    message = str(refused.value)
    assert repr(text) in message
    for word in words:
        assert word in message


def test_the_same_parameter_twice_is_refused():
    with pytest.raises(ValueError, match=r'/controller:lqr_r more than once'):
        ParameterSpace.parse(['/controller:lqr_r:1e-9:1e-2:log', 'controller:lqr_r:0:1'])
    with pytest.raises(ValueError, match=r'both whole and by index'):
        ParameterSpace.parse(['/c:w:0:1', '/c:w[0]:0:1'])
    ParameterSpace.parse(['/c:w[0]:0:1', '/c:w[1]:0:1'])  # two entries of one array: fine


@pytest.mark.parametrize('entry, described, words', [
    ('/n:p:0:1', None, ['node /n has no parameter', "'p'"]),
    ('/n:p:0:1', ('string', 'x'), ['string parameter', 'double']),
    ('/n:p:0:1', ('integer', 3), ['integer parameter']),
    ('/n:p[3]:0:1', ('double_array', [1.0, 2.0, 3.0]), ['index 3 is out of range', '[0] .. [2]']),
    ('/n:p:0:1', ('double_array', [1.0, 2.0]), ['array of 2 doubles', '[0] .. [1]']),
    ('/n:p[0]:0:1', ('double', 1.0), ['is a double, not an array']),
])
def test_an_entry_the_node_cannot_take_is_named(entry, described, words):
    problem = parameter_problem(TuneEntry.parse(entry), described)
    for word in words:
        assert word in problem, problem
    assert problem.startswith(f'tune entry {TuneEntry.parse(entry).key}')


def test_a_double_and_an_array_entry_are_tunable():
    assert parameter_problem(TuneEntry.parse('/n:p:0:1'), ('double', 0.5)) == ''
    assert parameter_problem(TuneEntry.parse('/n:p[1]:0:1'), ('double_array', [0, 0])) == ''


def test_positions_are_log10_of_log_entries_and_requests_set_whole_arrays():
    space = ParameterSpace.parse(['/controller:lqr_q_diag[1]:1e-2:1e8:log',
                                  '/controller:lqr_q_diag[3]:1e-2:1e8:log',
                                  '/controller:lqr_r:1e-10:1e-2:log', '/sky:c_sky:0:1e5'])
    assert space.bounds() == ((-2.0, -2.0, -10.0, 0.0), (8.0, 8.0, -2.0, 1e5))
    space = space.with_base({('controller', 'lqr_q_diag'): [5.0, 6.0, 7.0, 8.0],
                             ('controller', 'lqr_r'): 1e-4, ('sky', 'c_sky'): 300.0})
    assert space.nodes == ('controller', 'sky')
    assert space.base_values() == [6.0, 8.0, 1e-4, 300.0]
    requests = space.requests([3.0, -1.0, -4.0, 1234.5])
    assert requests == {'controller': {'lqr_q_diag': [5.0, 1000.0, 7.0, 0.1], 'lqr_r': 1e-4},
                        'sky': {'c_sky': 1234.5}}
    assert math.log10(requests['controller']['lqr_r']) == -4.0
    assert space.described([3.0, -1.0, -4.0, 1234.5]) == {
        '/controller:lqr_q_diag': [5.0, 1000.0, 7.0, 0.1], '/controller:lqr_r': 1e-4,
        '/sky:c_sky': 1234.5}
    assert space.position_of([10.0, 1.0, 1e-3, 0.0]) == [1.0, 0.0, -3.0, 0.0]
    with pytest.raises(ValueError, match=r'outside \[0, 100000\]'):
        space.position_of([10.0, 1.0, 1e-3, -1.0])
    with pytest.raises(ValueError, match='4 values, one per tune entry'):
        space.position_of([10.0])


def test_tune_and_search_space_are_exclusive_and_seeds_fit_the_entries():
    space = ParameterSpace.parse(['/sky:c_sky:0:1e5'])
    pso = PsoSettings(4, 2, lower=space.bounds()[0], upper=space.bounds()[1], seed=1)
    TuningSettings(pso=pso, search_space=TUNE, parameter_space=space, seed_parameters=(10.0,))
    with pytest.raises(ValueError, match='tune and search_space are exclusive'):
        TuningSettings(pso=pso, search_space='gains', parameter_space=space)
    with pytest.raises(ValueError, match='seed_designs'):
        TuningSettings(pso=pso, search_space=TUNE, parameter_space=space,
                       seed_designs=('passive',))
    with pytest.raises(ValueError, match=r'seed_parameters: -5 for /sky:c_sky'):
        TuningSettings(pso=pso, search_space=TUNE, parameter_space=space,
                       seed_parameters=(-5.0,))
