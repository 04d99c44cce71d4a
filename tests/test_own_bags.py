"""Issue 33 #9: a tuning stopped while it recorded continues with ``resume:=true``, which
replaces the bags that tuning began and refuses, saying what to do, any bag it did not make.
ROS-free: the bags are written by the project's own writer, as the recorders write them."""

import os
from types import SimpleNamespace

import pytest

from qc_bag.bag_writer import BagWriter
from qc_common.startup import BadInput
from qc_tuner.own_bags import (
    RESULT_KEY,
    check_tuning_bags,
    clear_tuning_bag,
    recorder_log,
)


def options(tmp_path, resume=True, seeds=(11, 12)):
    return SimpleNamespace(output=str(tmp_path / 'tune.yaml'), resume=resume,
                           best_episode_bag=str(tmp_path / 'tune_best'),
                           validation_bag=str(tmp_path / 'tune_validation'),
                           validation_seeds=seeds, backend='middleware')


def closed_bag(path, custom):
    writer = BagWriter(str(path), custom_data=custom)
    writer.add_topic('/state', 'sensor_msgs/msg/JointState')
    writer.close()


def unclosed_bag(path):
    os.mkdir(path)
    (path / f'{path.name}_0.mcap').write_bytes(b'\x89MCAP0\r\n')  # a recorder killed early


def test_no_bags_there_is_nothing_to_replace(tmp_path):
    assert check_tuning_bags(options(tmp_path)) == []


def test_the_tunings_own_bags_are_replaced_on_resume(tmp_path):
    opts = options(tmp_path)
    closed_bag(tmp_path / 'tune_best', {RESULT_KEY: opts.output})
    closed_bag(tmp_path / 'tune_validation', {'qc.plant.record_topics': 'state'})
    assert check_tuning_bags(opts) == [opts.best_episode_bag, opts.validation_bag]


def test_a_bag_named_by_a_relative_result_path_is_the_tunings(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    opts = options(tmp_path)
    closed_bag(tmp_path / 'tune_best', {RESULT_KEY: 'tune.yaml'})
    assert check_tuning_bags(opts) == [opts.best_episode_bag]


def test_a_bag_whose_recorder_never_closed_it_is_the_tunings_if_its_log_is_beside(tmp_path):
    opts = options(tmp_path)
    unclosed_bag(tmp_path / 'tune_best')
    with pytest.raises(BadInput, match="not this tuning's"):
        check_tuning_bags(opts)
    (tmp_path / 'tune_best.record.log').write_text('recording\n')
    assert recorder_log(opts.best_episode_bag) == str(tmp_path / 'tune_best.record.log')
    unclosed_bag(tmp_path / 'tune_validation')  # the plant was stopped while it wrote it
    assert check_tuning_bags(opts) == [opts.best_episode_bag, opts.validation_bag]


@pytest.mark.parametrize('custom', [{}, {RESULT_KEY: 'other.yaml'}, {'mine': 'yes'}])
def test_a_bag_that_names_another_result_or_none_is_refused(tmp_path, custom):
    opts = options(tmp_path)
    closed_bag(tmp_path / 'tune_best', custom)
    with pytest.raises(BadInput) as refused:
        check_tuning_bags(opts)
    assert opts.best_episode_bag in str(refused.value)
    assert 'best_episode_bag:=PATH' in str(refused.value)


def test_the_tunings_bag_without_resume_names_the_command_that_replaces_it(tmp_path):
    opts = options(tmp_path, resume=False)
    closed_bag(tmp_path / 'tune_best', {RESULT_KEY: opts.output})
    with pytest.raises(BadInput, match='resume:=true'):
        check_tuning_bags(opts)


@pytest.mark.parametrize('best', [None, {RESULT_KEY: 'other.yaml'}])
def test_a_validation_bag_beside_no_bag_of_the_tuning_is_refused(tmp_path, best):
    opts = options(tmp_path)
    if best is not None:
        closed_bag(tmp_path / 'tune_best', best)
    closed_bag(tmp_path / 'tune_validation', {'qc.plant.record_topics': 'state'})
    with pytest.raises(BadInput, match="not this tuning's"):
        check_tuning_bags(opts)


def test_a_users_bag_at_the_validation_path_is_refused(tmp_path):
    opts = options(tmp_path)
    closed_bag(tmp_path / 'tune_best', {RESULT_KEY: opts.output})
    closed_bag(tmp_path / 'tune_validation', {'my.study': 'keep'})
    with pytest.raises(BadInput, match='validation_bag:=PATH'):
        check_tuning_bags(opts)
    # without validation seeds the tuning writes no validation bag: it is none of its business
    assert check_tuning_bags(options(tmp_path, seeds=())) == [opts.best_episode_bag]


def test_clearing_a_bag_removes_it_and_what_the_tuning_kept_beside_it_only(tmp_path):
    opts = options(tmp_path)
    closed_bag(tmp_path / 'tune_best', {RESULT_KEY: opts.output})
    for beside in ('tune_best.record.log', 'tune_best.qos_overrides.yaml', 'tune_best.notes'):
        (tmp_path / beside).write_text('x')
    assert clear_tuning_bag(opts.best_episode_bag)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['tune_best.notes']
    assert not clear_tuning_bag(opts.best_episode_bag)
