"""What the plant shows of the road ahead on ``road_lookahead`` (ROS-free): each step's
look-ahead once, with its measurement noise, either right after the state before it (when the
road it needs is in: the controller takes it while it answers that step) or with its own
state."""

import numpy as np

__all__ = ['ShownLookahead']


class ShownLookahead:
    """The look-ahead of one episode, noisy by ``noise_std`` [m] drawn from ``noise_seed``:
    the same draws in step order whenever the road arrives."""

    def __init__(self, noise_std: float = 0.0, noise_seed: int = 0):
        self._noise_std = float(noise_std)
        self._noise = np.random.default_rng(noise_seed)
        # the last look-ahead shown: (heights, rates), views of the run's road ahead without
        # noise (valid while the run holds those samples: until its step moves past them)
        self._shown = None
        self._stamp = None   # its step's stamp [ns]

    def early(self, run):
        """``(stamp, lookahead)`` of step k+1 of ``run`` (at step k) if its road is in, else
        None."""
        lookahead = run.lookahead(later=1)
        if lookahead is None:
            return None
        self._shown, self._stamp = self._with_noise(lookahead), run.stamp_ns(run.k + 1)
        return self._stamp, self._shown

    def with_state(self, run, new: bool):
        """Step k's look-ahead to go out with its state, or None: none, or out already. A
        state sent again (not ``new``) shows the same again."""
        if not run.lookahead_steps:
            return None
        if new and self._stamp == run.stamp_ns():
            return None
        if new or self._shown is None:
            self._shown, self._stamp = self._with_noise(run.lookahead()), run.stamp_ns()
        return self._shown

    def _with_noise(self, lookahead):
        heights, rates = lookahead
        if self._noise_std > 0:
            heights = heights + self._noise.normal(0.0, self._noise_std, len(heights))
        return heights, rates
