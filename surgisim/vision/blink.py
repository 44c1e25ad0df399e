"""Blink-synchronised detection of laser spots and LED markers (Krupa 2003; seed 003, "Robust
detection": even frames laser on / markers off, odd frames markers on / laser off, selection by
temporal high-pass filtering).

For frame k of the group expected on (lasers or LEDs), with grey images g_k, g_{k-1}, g_{k-2}:
  on  = g_k - g_{k-1}        what turned on since the last frame;
  was = g_{k-2} - g_{k-1}    what was on two frames ago and off in between.
A feature is a blob of `on` above the threshold that passes the area and shape tests (and is not
cut by the image border) and whose
neighbourhood (max_motion_px, for moving features) was on at k-2: only a light toggling in step
with the frames does both, so static highlights, bright tissue and lights flashing at another
frequency are rejected. A group is found only whole: 4 spots, or 3 collinear markers; anything
else is reported lost rather than guessed. Pixels: origin at the top-left pixel's centre.
"""
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim.vision.spots import Blob, bright_blobs

GROUP_SIZE = {"laser": 4, "led": 3}


@dataclass(frozen=True)
class BlinkParams:
    diff_threshold: int
    min_area_px: int
    max_area_px: int
    max_elongation: float
    max_motion_px: int
    collinear_tol_px: float


@dataclass(frozen=True)
class BlinkDetection:
    """Features of one group in one frame: 4 spots or 3 markers (pixels), or None when lost."""

    group: str
    features: np.ndarray | None
    rejected: tuple[Blob, ...]
    status: str


def _collinear(points: np.ndarray, tol: float) -> np.ndarray | None:
    """The points ordered along their line if none is farther than tol (px) from it, else None."""
    centred = points - points.mean(axis=0)
    direction = np.linalg.svd(centred)[2][0]
    offsets = np.abs(centred @ np.array([-direction[1], direction[0]]))
    return points[np.argsort(centred @ direction)] if offsets.max() <= tol else None


class BlinkDetector:
    """Holds the last two grey frames; detect() takes frames in order."""

    def __init__(self, params: BlinkParams):
        self.params = params
        self._previous: deque = deque(maxlen=2)

    def detect(self, rgb: np.ndarray, group: str) -> BlinkDetection:
        p = self.params
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        history = tuple(self._previous)
        self._previous.append(grey)
        if len(history) < 2:
            return BlinkDetection(group, None, (), "warming up")
        g2, g1 = (h.astype(np.int16) for h in history)
        on = np.clip(grey.astype(np.int16) - g1, 0, 255).astype(np.uint8)
        was = g2 - g1
        accepted, rejected = [], []
        for b in bright_blobs(on, p.diff_threshold):
            shaped = b.fits(p.min_area_px, p.max_area_px, p.max_elongation)
            reach = int(np.ceil(np.sqrt(b.area / np.pi))) + p.max_motion_px
            u, v = int(round(b.u)), int(round(b.v))
            window = was[max(v - reach, 0):v + reach + 1, max(u - reach, 0):u + reach + 1]
            in_step = window.size > 0 and window.max() > p.diff_threshold
            (accepted if shaped and in_step else rejected).append(b)
        n = GROUP_SIZE[group]
        if len(accepted) != n:
            return BlinkDetection(group, None, tuple(rejected + accepted), f"lost: {len(accepted)} of {n} {group} blobs")
        points = np.array([b.uv for b in accepted])
        if group == "led":
            ordered = _collinear(points, p.collinear_tol_px)
            if ordered is None:
                return BlinkDetection(group, None, tuple(rejected + accepted), "lost: markers not collinear")
            points = ordered
        return BlinkDetection(group, points, tuple(rejected), "found")
