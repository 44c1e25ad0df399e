"""Servo gains. lambda(x) takes x = ||J^+ e||_inf, the velocity before the gain, as ViSP's
vpServo does (vpServo::computeControlLaw: e1 = J^+ e, v = -lambda(e1) e1)."""
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConstantGain:
    value: float

    def __call__(self, e1: np.ndarray) -> float:
        return self.value


@dataclass(frozen=True)
class AdaptiveGain:
    """ViSP's adaptive gain (vpAdaptiveGain; DESIGN.md reference facts):
    lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf, with x = ||e1||_inf.
    at_zero = l0, at_infinity = linf, slope_at_zero = l0' (1/s, 1/s, 1/s per unit of x)."""

    at_zero: float
    at_infinity: float
    slope_at_zero: float

    def __call__(self, e1: np.ndarray) -> float:
        a = self.at_zero - self.at_infinity
        b = self.slope_at_zero / a if a else 0.0
        return a * float(np.exp(-b * np.abs(e1).max())) + self.at_infinity
