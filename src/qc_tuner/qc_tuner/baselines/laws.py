"""What stands in a law design's place of the state convention: a design everywhere in the
tuner is a pair ``(gains, state_convention)``, a law's is ``(its design, PREVIEW_LQ)`` or
``(its design, DAMPER_LAW)``, so the fits, the measurements and the comparison take all alike."""

__all__ = ['DAMPER_LAW', 'LAW_CONVENTIONS', 'PREVIEW_LQ', 'is_law']

PREVIEW_LQ = 'preview_lq'
"""The preview LQ's (``qc_tuner.baselines.preview_lq``)."""
DAMPER_LAW = 'damper_law'
"""A semi-active damper's switching law's (``qc_tuner.baselines.damper_laws``)."""
LAW_CONVENTIONS = (PREVIEW_LQ, DAMPER_LAW)


def is_law(convention: str) -> bool:
    return convention in LAW_CONVENTIONS
