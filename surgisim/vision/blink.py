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
else is reported lost rather than guessed, with one exception: a laser group with one spot
missing (hidden behind the shaft, as seen from a fixed camera) is completed from the last group,
for at most carry_frames laser frames in a row. The three spots found are matched to three of the
last four (each within max_motion_px of its own; the assignment of least total distance), the
affine map that takes those three to where they are now (exact from three points) moves the
fourth, and the status says "carried". Over a few frames the image of the beams' planar pattern
changes by a near-affine map (the perspective's share is second order in the motion). Pixels:
origin at the top-left pixel's centre.
"""
from itertools import permutations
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
    carry_frames: int = 0       # laser frames in a row a 3-spot group may be completed (module docstring)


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
        self._spots: np.ndarray | None = None   # the last laser group, found or completed
        self._carried = 0                        # laser frames completed in a row

    def detect(self, rgb: np.ndarray, group: str) -> BlinkDetection:
        p = self.params
        grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        history = tuple(self._previous)
        self._previous.append(grey)
        if len(history) < 2:
            return BlinkDetection(group, None, (), "warming up")
        g2, g1 = history
        on = cv2.subtract(grey, g1)                   # max(grey - g1, 0): uint8 saturates
        accepted, rejected = [], []
        for b in bright_blobs(on, p.diff_threshold):
            shaped = b.fits(p.min_area_px, p.max_area_px, p.max_elongation)
            reach = int(np.ceil(np.sqrt(b.area / np.pi))) + p.max_motion_px
            u, v = int(round(b.u)), int(round(b.v))
            rows, columns = slice(max(v - reach, 0), v + reach + 1), slice(max(u - reach, 0), u + reach + 1)
            was = g2[rows, columns]          # was it on two frames back (saturating, as on: threshold >= 0)
            in_step = was.size > 0 and cv2.subtract(was, g1[rows, columns]).max() > p.diff_threshold
            (accepted if shaped and in_step else rejected).append(b)
        n = GROUP_SIZE[group]
        points = np.array([b.uv for b in accepted]).reshape(-1, 2)
        if group == "laser":
            return self._laser(points, tuple(rejected), tuple(accepted))
        if len(accepted) != n:
            return BlinkDetection(group, None, tuple(rejected + accepted), f"lost: {len(accepted)} of {n} {group} blobs")
        ordered = _collinear(points, p.collinear_tol_px)
        if ordered is None:
            return BlinkDetection(group, None, tuple(rejected + accepted), "lost: markers not collinear")
        return BlinkDetection(group, ordered, tuple(rejected), "found")

    def _laser(self, points: np.ndarray, rejected: tuple, accepted: tuple) -> BlinkDetection:
        """The laser group: four spots found, or three completed from the last group."""
        last, self._spots = self._spots, None
        if len(points) == 4:
            self._spots, self._carried = points, 0
            return BlinkDetection("laser", points, rejected, "found")
        if len(points) == 3 and last is not None and self._carried < self.params.carry_frames:
            completed = complete(last, points, self.params.max_motion_px)
            if completed is not None:
                self._spots, self._carried = completed, self._carried + 1
                return BlinkDetection("laser", completed, rejected, "carried: 3 of 4 laser blobs")
        return BlinkDetection("laser", None, rejected + accepted, f"lost: {len(points)} of 4 laser blobs")


def complete(last: np.ndarray, found: np.ndarray, max_motion_px: float) -> np.ndarray | None:
    """The four spots: found (3, 2) px matched to three of last (4, 2), the fourth moved by the
    affine map that takes those three to found (module docstring); None when no assignment keeps
    every spot within max_motion_px of its own or those three stood (nearly) collinear in last."""
    best, best_cost = None, np.inf
    for order in permutations(range(4), 3):
        moves = np.linalg.norm(found - last[list(order)], axis=1)
        if moves.max() <= max_motion_px and moves.sum() < best_cost:
            best, best_cost = order, moves.sum()
    if best is None:
        return None
    before = np.column_stack([last[list(best)], np.ones(3)])
    spread = np.linalg.norm(np.diff(last[list(best)], axis=0), axis=1).max()
    if abs(np.linalg.det(before)) <= 1e-3 * spread**2:
        return None
    affine = np.linalg.solve(before, found)                    # (3, 2): [u v 1] @ affine
    missing = ({0, 1, 2, 3} - set(best)).pop()
    return np.vstack([found, np.append(last[missing], 1.0) @ affine])
