"""An episode's trajectory: every state the plant published in it and the force it took for
each, kept for the ``episode_trajectory`` message (``qc_common.trajectory_msg``).

The values are kept as the plant put them into its ``state`` messages and as it decoded them
from the controller's ``actuator_force``, so the array holds the same floats bit for bit.
"""

import numpy as np

from qc_common.trajectory_msg import COLUMNS

__all__ = ['EpisodeTrajectory', 'LAST_FORCE_WAIT_SEC']

LAST_FORCE_WAIT_SEC = 0.5
"""How long after an episode's end the plant waits for the controller's answer to the last
state before it publishes the trajectory without it (NaN) [s]."""


class EpisodeTrajectory:
    """The rows of one episode, filled as it runs.

    A state's force comes after the state (the controller answers it); the last state's force
    comes after the episode's end, when the plant no longer steps: ``complete`` says whether
    every state has its force.
    """

    def __init__(self, episode: str):
        self.episode = episode
        self._states = []   # (stamp_ns, positions, velocities)
        self._forces = []   # the force taken for state k, at index k
        self.ended_at = None  # the caller's monotonic time of the episode's end [s]

    def add_state(self, stamp_ns: int, positions, velocities) -> None:
        self._states.append((stamp_ns, positions, velocities))

    def add_force(self, force: float) -> None:
        """The force taken for the earliest state without one."""
        if len(self._forces) < len(self._states):
            self._forces.append(force)

    @property
    def last_stamp_ns(self):
        """Stamp of the last state kept, or None."""
        return self._states[-1][0] if self._states else None

    @property
    def complete(self) -> bool:
        return len(self._forces) == len(self._states)

    def array(self) -> np.ndarray:
        """Shape (states, len(COLUMNS)) (``qc_common.trajectory_msg.COLUMNS``); NaN force where
        none was taken."""
        rows = np.full((len(self._states), len(COLUMNS)), np.nan)
        if self._states:
            stamps, positions, velocities = zip(*self._states)
            rows[:, 0] = stamps
            rows[:, 1:4] = positions
            rows[:, 4:7] = velocities
            rows[:len(self._forces), 7] = self._forces
        return rows
