"""Which end report of an episode is the plant's (ROS-free): anyone may publish on
``episode_status``, and a client that believed a stray "finished, diverged" would score a good
design +inf. The plant's end report carries the ``episode_id`` of its start report; one of that
name with another id is not the plant's, and two with its id that disagree are settled by the
plant's trajectory (its row count is the states the plant published) or not at all."""

from qc_common.episode import EpisodeFinished, EpisodeStarted

__all__ = ['plant_end_report']


def plant_end_report(statuses, name: str, trajectory_rows=None):
    """``(report, ignored, conflict)`` of episode ``name`` among ``statuses`` (parsed
    ``episode_status`` messages, in arrival order): the plant's end report or None; the end
    reports of that name that are not the plant's; and '' or why the plant's cannot be told
    (two with its id that disagree, the trajectory of ``trajectory_rows`` rows not settling
    it)."""
    started = next((s for s in statuses if isinstance(s, EpisodeStarted) and s.episode == name),
                   None)
    ends = [s for s in statuses if isinstance(s, EpisodeFinished) and s.episode == name]
    # refused before its start: no start report, and the plant's end report has no id
    wanted = started.episode_id if started is not None else ''
    ours = [s for s in ends if s.episode_id == wanted]
    ignored = [s for s in ends if s.episode_id != wanted]
    if not ours:
        return None, ignored, ''
    if all(s == ours[0] for s in ours):
        return ours[0], ignored, ''
    if trajectory_rows is not None:
        matching = [s for s in ours if s.states == trajectory_rows]
        if len({(s.outcome, s.steps) for s in matching}) == 1:
            return matching[0], ignored + [s for s in ours if s not in matching], ''
    outcomes = ', '.join(f'{s.outcome.value} after {s.steps} steps' for s in ours)
    return None, ignored, (f'episode {name!r} has {len(ours)} end reports with its id that '
                           f'disagree ({outcomes}): another node publishes on episode_status')
