"""An episode's trajectory: every state the plant published in it and the force it took for
each, kept for the ``episode_trajectory`` message (``qc_common.trajectory_msg``).

The values are kept as the plant put them into its ``state`` messages and as it decoded them
from the controller's ``actuator_force``, so the array holds the same floats bit for bit.

The rows go into an array made for the episode's states when it starts (its step count is
known then), 64 B per state where a list of tuples took six times that; an episode of more
steps than ``MAX_TRAJECTORY_STEPS`` keeps none (``trajectory_not_kept``).
"""

import math
import struct

import numpy as np

from qc_common.trajectory_msg import COLUMNS
from qc_model.ranges import TUNING_STEPS_MAX

__all__ = ['EpisodeTrajectory', 'LAST_FORCE_WAIT_SEC', 'MAX_TRAJECTORY_ROWS',
           'MAX_TRAJECTORY_STEPS', 'ROW_BYTES', 'trajectory_not_kept']

LAST_FORCE_WAIT_SEC = 0.5
"""How long after an episode's end the plant waits for the controller's answer to the last
state before it publishes the trajectory without it (NaN) [s]."""

ROW_BYTES = 8 * len(COLUMNS)
"""Memory one state takes in a trajectory, and in its message [B]."""

MAX_TRAJECTORY_STEPS = TUNING_STEPS_MAX
"""Most steps of an episode whose trajectory is kept: 2 000 000, 128 MB of rows, 33 min of sim
time at dt = 1 ms; the longest episode a tuning asks for, so every tuning episode keeps its
own. Sending it copies the rows a few times more (the message's data, rclpy's C message, the
DDS writer's sample), so this also bounds the plant's peak while it publishes; the ranges of
``duration`` and ``dt`` alone admit 1e11 steps, 6.4 TB."""

MAX_TRAJECTORY_ROWS = MAX_TRAJECTORY_STEPS + 1
"""Most states (rows) one trajectory holds: states 0 .. steps."""

_FORCE = COLUMNS.index('actuator_force')
_PACK_ROW = struct.Struct(f'={len(COLUMNS)}d').pack_into  # a row in one call: it is per step


def trajectory_not_kept(steps: int) -> str:
    """'' if an episode of ``steps`` steps (``steps + 1`` states) may keep its trajectory, else
    why it keeps none (for the log and the end report)."""
    if steps <= MAX_TRAJECTORY_STEPS:
        return ''
    return (f'episode_trajectory not kept: {steps} steps, more than the '
            f'{MAX_TRAJECTORY_STEPS} ({MAX_TRAJECTORY_ROWS * ROW_BYTES / 1e6:.0f} MB) one '
            'episode may keep; none is sent')


class EpisodeTrajectory:
    """The rows of one episode of at most ``states`` states, filled as it runs.

    A state's force comes after the state (the controller answers it); the last state's force
    comes after the episode's end, when the plant no longer steps: ``complete`` says whether
    every state has its force.

    Raises
    ------
    ValueError
        If ``states`` is beyond ``MAX_TRAJECTORY_ROWS`` (ask ``trajectory_not_kept`` first).
    """

    def __init__(self, episode: str, states: int):
        if not 0 < states <= MAX_TRAJECTORY_ROWS:
            raise ValueError(f'a trajectory holds 1 to {MAX_TRAJECTORY_ROWS} states, not '
                             f'{states}')
        self.episode = episode
        # np.empty: the pages are taken as rows are written, so an episode stopped early
        # costs what it ran
        self._rows = np.empty((states, len(COLUMNS)))
        self._row_bytes = memoryview(self._rows).cast('B')
        self._states = 0
        self._forces = 0             # states with their force (the first ones)
        self._last_stamp_ns = None
        self.ended_at = None  # the caller's monotonic time of the episode's end [s]

    def add_state(self, stamp_ns: int, positions, velocities) -> None:
        """State k: its stamp [ns], positions z1, z2, zr [m] and velocities [m/s]; its force
        NaN until ``add_force``.

        Raises
        ------
        IndexError
            If the trajectory already holds the ``states`` it was made for.
        """
        if self._states == len(self._rows):
            raise IndexError(f'trajectory of episode {self.episode!r} is full: '
                             f'{self._states} states')
        _PACK_ROW(self._row_bytes, self._states * ROW_BYTES, stamp_ns, *positions,
                  *velocities, math.nan)
        self._states += 1
        self._last_stamp_ns = stamp_ns

    def add_force(self, force: float) -> None:
        """The force taken for the earliest state without one [N]."""
        if self._forces < self._states:
            self._rows[self._forces, _FORCE] = force
            self._forces += 1

    @property
    def last_stamp_ns(self):
        """Stamp of the last state kept [ns], or None."""
        return self._last_stamp_ns

    @property
    def complete(self) -> bool:
        return self._forces == self._states

    def array(self) -> np.ndarray:
        """Shape (states, len(COLUMNS)) (``qc_common.trajectory_msg.COLUMNS``); NaN force where
        none was taken. A read-only view of the rows kept (no copy of a long episode); a force
        added later shows in it."""
        rows = self._rows[:self._states]
        rows.flags.writeable = False
        return rows
