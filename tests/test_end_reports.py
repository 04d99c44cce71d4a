"""Issue 33 #5: an end report someone else publishes on ``episode_status`` is not believed.
The plant's end report names its start report's id; a report of that name with another id
is ignored, two with its id that disagree are settled by the plant's trajectory or refused,
and "diverged" is not believed of a whole episode whose states never left the divergence
limit. ROS-free, then over DDS with a node that lies, as the issue found."""

import json

import numpy as np
from std_msgs.msg import String
from support.ros2cli import poll

from qc_client.end_reports import plant_end_report
from qc_client.sil_client import EpisodeResult, SilClient
from qc_common.episode import EpisodeFinished, EpisodeStarted, Outcome, parse_status
from qc_common.qos import EPISODE_QOS
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import divergence_contradicted


def started(name='e1', episode_id='abc'):
    return EpisodeStarted(name, 0.004, 3.0, episode_id)


def finished(outcome=Outcome.DONE, name='e1', episode_id='abc', steps=750, states=751):
    return EpisodeFinished(name, outcome, steps, states, 3.0, 1.0, '', 0.0, episode_id)


def test_the_end_report_round_trips_its_id():
    report = finished()
    assert parse_status(report.to_json()) == report
    assert json.loads(report.to_json())['episode_id'] == 'abc'


def test_the_plants_report_is_the_one_with_its_start_reports_id():
    fake = finished(Outcome.DIVERGED, episode_id='')  # the issue's: no id
    other = finished(Outcome.DIVERGED, episode_id='zzz')
    plant = finished()
    report, ignored, conflict = plant_end_report([started(), fake, other, plant], 'e1')
    assert report == plant and ignored == [fake, other] and conflict == ''
    assert plant_end_report([started(), fake], 'e1')[0] is None  # the plant's is not in yet


def test_an_episode_refused_before_its_start_is_believed_without_an_id():
    refused = finished(Outcome.PREEMPTED, episode_id='', steps=0, states=0)
    assert plant_end_report([refused], 'e1') == (refused, [], '')


def test_the_same_report_twice_is_one_report():
    plant = finished()
    assert plant_end_report([started(), plant, plant], 'e1') == (plant, [], '')


def test_two_reports_with_the_id_that_disagree_are_settled_by_the_trajectory_or_refused():
    lie = finished(Outcome.DIVERGED, steps=10, states=11)  # a copy of the id
    plant = finished()
    report, ignored, conflict = plant_end_report([started(), lie, plant], 'e1',
                                                 trajectory_rows=751)
    assert report == plant and ignored == [lie] and conflict == ''
    report, _, conflict = plant_end_report([started(), lie, plant], 'e1')
    assert report is None and 'disagree' in conflict and 'diverged after 10 steps' in conflict


def result_of(outcome, peak, states):
    t = np.arange(states) * 0.004
    positions = np.zeros((states, 3))
    positions[:, 0] = peak * np.sin(t)
    return EpisodeResult(finished(outcome, states=states), t, positions, np.zeros((states, 3)),
                         np.zeros(states))


def test_diverged_is_not_believed_of_a_whole_episode_within_the_limit():
    spec = EpisodeSpec()  # 750 steps, divergence limit 10
    why = divergence_contradicted(spec, result_of(Outcome.DIVERGED, 0.1, 751))
    assert 'stayed within divergence_limit 10' in why
    # a plant that diverges ends early, or shows the state beyond the limit: believed
    assert divergence_contradicted(spec, result_of(Outcome.DIVERGED, 0.1, 300)) == ''
    assert divergence_contradicted(spec, result_of(Outcome.DIVERGED, 20.0, 751)) == ''
    assert divergence_contradicted(spec, result_of(Outcome.DONE, 0.1, 751)) == ''


def test_a_node_that_publishes_diverged_for_the_running_episode_is_not_believed(
        start_set, ros_node):
    """The issue's fake: a node that answers every start report with "finished, diverged"
    for that episode. The client takes the plant's report (done) and warns."""
    node, spinner = ros_node
    start_set('/w0', plant={'autostart': False})
    liar = node.create_publisher(String, '/w0/episode_status', EPISODE_QOS)
    told = []

    def lie(msg):
        status = parse_status(msg.data)
        if isinstance(status, EpisodeStarted) and status.episode not in told:
            told.append(status.episode)
            liar.publish(String(data=finished(Outcome.DIVERGED, status.episode, '', 3,
                                              4).to_json()))
    node.create_subscription(String, '/w0/episode_status', lie, EPISODE_QOS)
    client = SilClient(node, spinner, '/w0')
    client.wait_until_connected(30.0)
    poll(lambda: liar.get_subscription_count() > 0, timeout=10.0)
    result = client.run_episode('lied_about', 60.0)
    assert told == ['lied_about']  # the lie was told, before the plant's end report
    assert result.outcome is Outcome.DONE, result.status
    assert len(result.time) == result.status.states > 4
