"""Image point feature: value and interaction matrix (Chaumette & Hutchinson 2006; seed 003,
"Image jacobian or interaction matrix").

s_dot = L v_c with v_c = [v; w] the camera twist in the camera frame (OpenCV axes), for a point
fixed in the scene at depth Z (m) along the optical axis.
"""
from dataclasses import dataclass

import numpy as np

from surgisim.camera.model import Intrinsics


def interaction_normalized(x: float, y: float, Z: float) -> np.ndarray:
    """2x6 interaction matrix of a normalized image point (x, y) = (X/Z, Y/Z)."""
    return np.array([
        [-1.0 / Z, 0.0, x / Z, x * y, -(1.0 + x * x), y],
        [0.0, -1.0 / Z, y / Z, 1.0 + y * y, -x * y, -x],
    ])


def interaction_pixel(uv: np.ndarray, Z: float, intr: Intrinsics) -> np.ndarray:
    """2x6 interaction matrix of a pixel point (u, v): diag(fx, fy) times the normalized one."""
    x, y = intr.normalized(uv)
    return np.diag([intr.fx, intr.fy]) @ interaction_normalized(x, y, Z)


@dataclass(frozen=True)
class PixelPoint:
    """A pixel point as a visual feature (ViSP's vpFeaturePoint shape, in pixels): its value s =
    (u, v), the depth Z (m) its interaction matrix assumes (an estimate) and the intrinsics it is
    computed with (a calibration, possibly wrong)."""

    s: np.ndarray
    Z: float
    intrinsics: Intrinsics

    def interaction(self) -> np.ndarray:
        return interaction_pixel(self.s, self.Z, self.intrinsics)

    def error(self, desired: "PixelPoint") -> np.ndarray:
        return self.s - desired.s
