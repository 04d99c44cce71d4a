"""The controller's laws as the offline backend runs them (ROS-free): ``p`` linear laws side
by side, ``u_k = -S x_k + r zr_k - a f_k - w_k``, made from gains in either state convention,
from preview LQ designs (their road ahead folded into the feed-forward ``w``), or from any mix of
designs (``qc_tuner.baselines.preview_lq``); and beside them a semi-active damper's switching
laws (``switching``: the episode loop asks ``qc_controller.damper_laws`` for their force)."""

from dataclasses import dataclass, replace

import numpy as np

from qc_model.conventions import DEFLECTION_TRANSFORM
from qc_tuner.baselines.laws import DAMPER_LAW, is_law
from qc_tuner.episode_spec import EpisodeSpec

__all__ = ['LinearLaw']


@dataclass(frozen=True)
class LinearLaw:
    """``p`` linear control laws, ``u_k = -S x_k + r zr_k - a f_k - w_k`` on the absolute state
    ``x_k``, the road under the wheel ``zr_k`` and the applied force ``f_k`` (the lag's state):
    fixed gains, and the preview LQ, whose road ahead is the feed-forward ``w``."""

    state_gains: np.ndarray        # S (4, p)
    road_gain: np.ndarray          # r (p,)
    applied_gain: np.ndarray       # a (p,): 0 without a lag
    feedforward: np.ndarray = None  # w (n, p) [N] over the episode's states; None: 0
    switching: tuple = None        # per law: None, or its DamperLawDesign (then S, r, a, w: 0)

    @classmethod
    def of_gains(cls, spec: EpisodeSpec, gains) -> 'LinearLaw':
        """``u = -K x_c`` in ``spec``'s convention, each row of ``gains`` ``(p, 4)``."""
        gains = np.asarray(gains, dtype=float).reshape(-1, 4)
        # x_c = T x - zr e3 (deflection) or x: fold T into K once for all steps
        if spec.state_convention == 'deflection':
            return cls((gains @ DEFLECTION_TRANSFORM).T, gains[:, 2], np.zeros(len(gains)))
        return cls(gains.T, np.zeros(len(gains)), np.zeros(len(gains)))

    @classmethod
    def of_preview(cls, spec: EpisodeSpec, designs) -> 'LinearLaw':
        """The preview LQs ``designs`` (``qc_controller.preview_lq.PreviewLQ``) on ``spec``'s
        road, each seeing its own number of samples ahead exactly (the plant's look-ahead
        without noise): ``-K (x - zr e) - K_f f`` and the increments ahead fed forward."""
        level = np.array([1.0, 0.0, 1.0, 0.0])
        ahead = max((design.lookahead_steps for design in designs), default=0)
        heights, _ = spec.road.sample(np.arange(spec.steps + 1 + ahead) * spec.dt_ns * 1e-9)
        increments = np.diff(heights)  # d_k = zr_{k+1} - zr_k
        state_gains = np.array([design.feedback[:4] for design in designs]).T
        applied = np.array([design.feedback[4] if design.feedback.size > 4 else 0.0
                            for design in designs])
        feedforward = np.zeros((spec.steps + 1, len(designs)))
        for i, design in enumerate(designs):
            if design.lookahead_steps:  # w_k = sum_j K_j d_{k+j}
                feedforward[:, i] = np.correlate(increments, design.preview,
                                                 'valid')[:spec.steps + 1]
        return cls(state_gains, level @ state_gains, applied, feedforward)

    @classmethod
    def of_designs(cls, spec: EpisodeSpec, designs) -> 'LinearLaw':
        """One law per ``(gains, state_convention)`` or law design
        (``qc_tuner.baselines.preview_lq``) of ``designs``; a design that cannot be made is NaN
        (it diverges)."""
        laws, previews, at = [], [], []
        for gains, convention in designs:
            if convention == DAMPER_LAW:
                laws.append(cls.of_switching(spec, gains))
                continue
            if not is_law(convention):
                laws.append(cls.of_gains(replace(spec, state_convention=convention), gains))
                continue
            try:
                previews.append(gains.on(spec))
                at.append(len(laws))
                laws.append(None)  # made below, all on one sampling of the road
            except ValueError:
                laws.append(cls.of_gains(spec, [np.nan] * 4))
        if previews:
            made = cls.of_preview(spec, previews)
            for column, index in enumerate(at):
                laws[index] = made.column(column)
        return cls.joined(laws, spec.steps + 1)

    @classmethod
    def of_switching(cls, spec: EpisodeSpec, design) -> 'LinearLaw':
        """A switching law (``DamperLawDesign``); NaN (it diverges) on a car without a
        semi-active damper, which has no range to switch in."""
        if not spec.realistic.actuator.semi_active:
            return cls.of_gains(spec, [np.nan] * 4)
        law = cls.of_gains(spec, [0.0] * 4)
        return replace(law, switching=(design,))

    def column(self, i: int) -> 'LinearLaw':
        """Law ``i`` alone."""
        return LinearLaw(self.state_gains[:, i:i + 1], self.road_gain[i:i + 1],
                         self.applied_gain[i:i + 1],
                         None if self.feedforward is None else self.feedforward[:, i:i + 1],
                         None if self.switching is None else self.switching[i:i + 1])

    @classmethod
    def joined(cls, laws, states: int) -> 'LinearLaw':
        """The laws of ``laws`` side by side (``states``: the episode's, for the
        feed-forward; None, as the episode loop's fast path wants it, when no law has one)."""
        def feedforward(law):
            return law.feedforward if law.feedforward is not None else np.zeros((states, len(law)))
        fed = any(law.feedforward is not None for law in laws)
        switched = any(law.switching is not None for law in laws)
        return cls(np.concatenate([law.state_gains for law in laws], axis=1),
                   np.concatenate([law.road_gain for law in laws]),
                   np.concatenate([law.applied_gain for law in laws]),
                   np.concatenate([feedforward(law) for law in laws], axis=1) if fed else None,
                   tuple(design for law in laws for design in (
                       law.switching or (None,) * len(law))) if switched else None)

    def __len__(self) -> int:
        return self.state_gains.shape[1]
