"""Repetitive control of a periodic disturbance (breathing), plugged into a feedback loop, and
the online estimate of its period (seed 003, "Breathing motion compensation with a flexible
endoscope"; Ott et al., repetitive control of a flexible endoscope at 25 Hz).

Discretisation, per control period T (k the period's index, e(k) the error measured then,
pixels; N = round(period / T) samples per breathing period, lead samples of phase advance):
    u(k) = sum_j q_j [u(k - N + j) + k_r e(k - N + j + lead)],   j = -m .. m
the standard u_rep(t) = Q[u_rep(t - T_p) + k_r e(t - T_p + lead)] with Q a zero-phase FIR
low-pass (Hann weights q_j over 2 m + 1 taps, sum 1: Q(1) = 1), causal because N > m + lead.
Plugged into the reference of the feedback loop (e -> e + u), the learning converges where
|Q (1 - k_r z^lead T(z))| < 1, T the feedback loop's complementary sensitivity (Tomizuka's
plug-in repetitive control): z^lead cancels T's phase at the breathing harmonics (lead about the
loop delay plus 1 / gain for an integrating loop), and Q cuts learning where it cannot cancel.
Before N samples have passed, u = 0. Samples are pixels; k_r dimensionless.

Period: prediction/period.py estimate_period, on the disturbance the controller infers.
"""
from collections import deque

import numpy as np


def hann_taps(n: int) -> np.ndarray:
    """Zero-phase low-pass FIR: n (odd) Hann weights, sum 1 (n = 1: no filtering)."""
    if n % 2 == 0 or n < 1:
        raise ValueError(f"expected an odd number of taps, got {n}")
    w = np.hanning(n + 2)[1:-1]
    return w / w.sum()


class RepetitiveController:
    """u(k) from the past errors and outputs (see the module docstring); channels per sample."""

    def __init__(self, gain: float, taps: int, lead: int, max_period: int, channels: int = 2):
        self.gain, self.q, self.lead = gain, hann_taps(taps), lead
        self.m = taps // 2
        size = max_period + self.m + 2
        self.e: deque = deque([np.zeros(channels)] * size, maxlen=size)   # e(k - size + 1) .. e(k)
        self.u: deque = deque([np.zeros(channels)] * size, maxlen=size)   # u(k - size) .. u(k - 1)
        self.samples = 0

    def update(self, e: np.ndarray, period: int) -> np.ndarray:
        """Record e(k) and return u(k) for a period of `period` samples (> taps // 2 + lead)."""
        if period <= self.m + self.lead or period > len(self.u) - self.m:
            raise ValueError(f"period {period} outside ({self.m + self.lead}, {len(self.u) - self.m}]")
        self.e.append(np.asarray(e, dtype=float))
        u = np.zeros_like(self.e[-1])
        if self.samples >= period + self.m:
            for j, qj in zip(range(-self.m, self.m + 1), self.q):
                # u(k - N + j) is u[-(N - j)]; e(k - N + j + lead) is e[-(N - j - lead) - 1]
                u = u + qj * (self.u[-(period - j)] + self.gain * self.e[-(period - j - self.lead) - 1])
        self.u.append(u)
        self.samples += 1
        return u
