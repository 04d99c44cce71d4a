"""An independent ISO 2631-1 Wk weighting and ride figures of a recorded episode, for checking
the product's own (``qc_analysis.ride_metrics``)."""

import numpy as np
from scipy import signal

from support.reference_model import TABLE1, second_order

# ISO 2631-1:1997 Table 3, weighting Wk (factors x 1000), at some one-third-octave bands
ISO_WK_TABLE = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 5.0: 1039, 6.3: 1054, 8.0: 1036,
                16.0: 768, 31.5: 405}


def iso_wk():
    """ISO 2631-1 Wk as a product of its four factors (Annex A), as an LTI system."""
    w = {k: 2 * np.pi * f for k, f in dict(f1=0.4, f2=100, f3=12.5, f4=12.5, f5=2.37,
                                             f6=3.35).items()}
    factors = [signal.lti([1, 0, 0], [1, w['f1'] * np.sqrt(2), w['f1'] ** 2]),
               signal.lti([w['f2'] ** 2], [1, w['f2'] * np.sqrt(2), w['f2'] ** 2]),
               signal.lti([1 / w['f3'], 1], [1 / w['f4'] ** 2, 1 / (0.63 * w['f4']), 1]),
               signal.lti([1, w['f5'] / 0.91, w['f5'] ** 2], [1, w['f6'] / 0.91, w['f6'] ** 2])]
    num, den = np.array([1.0]), np.array([1.0])
    for f in factors:
        num, den = np.polymul(num, f.num), np.polymul(den, f.den)
    return signal.lti(num, den)


def wk_rms(time, acceleration):
    """RMS of the Wk-weighted ``acceleration`` sampled at ``time`` (from rest), by scipy's
    ``lsim`` of ``iso_wk`` (linear between samples)."""
    _, weighted, _ = signal.lsim(iso_wk(), acceleration, time)
    return float(np.sqrt(np.mean(weighted ** 2)))


def body_acceleration(positions, velocities, force, car=TABLE1):
    """z1'' from the mass, damping and stiffness matrices of ``second_order``."""
    M, C, K, F_u, _, _ = second_order(**car)
    q, q_rate = positions[:, :2], velocities[:, :2]
    return ((-(C @ q_rate.T) - (K @ q.T))[0] + F_u[0] * force) / M[0, 0]
