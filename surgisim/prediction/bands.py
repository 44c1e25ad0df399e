"""Physiological bands: the admissible range of each rhythm's fundamental and the prefilter that
isolates it (seed 003, "Physiological motions compensation": slow breathing, fast heartbeat).

Ranges (DESIGN.md, "Reference facts for results that carry"): breathing 0.15-0.5 Hz
(ventilated 0.17-0.33, spontaneous wider), heart 0.8-2.0 Hz (human rest 1.0-1.7, anaesthetised
pigs 1.3-2), the heart's widened by 15% for rate steps, the breathing's upward (its tracker
locks once its window, two of the longest periods, is full: 16.7 s at 0.12 Hz). A fixed prefilter's phase lag does not bias a
period; its group delay does delay the response to a rate step, hence the heart's mild
2nd-order high-pass (harmonic.py removes the breathing before it). The breathing's 4th-order
low-pass at its fastest fundamental keeps the heart out of its tracker (-35 dB at 1 Hz).

Prefilters: even-order Butterworth, biquads by the bilinear transform of R. Bristow-Johnson's
"Audio EQ Cookbook"; section k has Q = 1 / (2 sin((2k - 1) pi / 2N)).
"""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Band:
    """One physiological component: the nominal (start) and admissible fundamental (Hz),
    prefilter ("lowpass" or "highpass", cutoff Hz, even order), and the autocorrelation's
    segment in longest admissible periods (period.py: one fixed window for every lag)."""

    f0_hz: float
    f_min_hz: float
    f_max_hz: float
    prefilter: str
    prefilter_hz: float
    prefilter_order: int
    segment: float = 1.0


BREATHING = Band(0.27, 0.12, 0.6, prefilter="lowpass", prefilter_hz=0.6, prefilter_order=4)
HEART = Band(1.25, 0.65, 2.5, prefilter="highpass", prefilter_hz=0.5, prefilter_order=2, segment=0.35)


def butterworth(kind: str, cutoff_hz: float, dt: float, order: int) -> np.ndarray:
    """Second-order sections (order/2, 6) [b0 b1 b2 a0 a1 a2], normalised to a0 = 1."""
    w0 = 2 * np.pi * cutoff_hz * dt
    c = np.cos(w0)
    b = {"lowpass": np.array([1 - c, 2 * (1 - c), 1 - c]) / 2, "highpass": np.array([1 + c, -2 * (1 + c), 1 + c]) / 2}[kind]
    sections = []
    for k in range(1, order // 2 + 1):
        alpha = np.sin(w0) * np.sin((2 * k - 1) * np.pi / (2 * order))
        sections.append(np.concatenate((b, [1 + alpha, -2 * c, 1 - alpha])) / (1 + alpha))
    return np.array(sections)


def filter_step(sos: np.ndarray, state: np.ndarray, x: float) -> float:
    """One sample through the sections (transposed direct form II); state (sections, 2), updated in place."""
    for (b0, b1, b2, _, a1, a2), z in zip(sos, state):
        y = b0 * x + z[0]
        z[0], z[1] = b1 * x - a1 * y + z[1], b2 * x - a2 * y
        x = y
    return x
