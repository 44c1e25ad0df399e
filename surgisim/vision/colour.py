"""Coloured-marker detection with OpenCV: painted landmarks on tissue, a coloured marker on an
instrument.

The RGB image goes to HSV (OpenCV's ranges: hue 0-179, saturation and value 0-255); pixels whose
hue lies within hue_tol of the marker's hue, and saturation and value above their floors, form
8-connected regions; of those that pass the area and shape tests (vision/spots.py Blob.fits) the
largest is the marker, with its centroid (px, origin at the top-left pixel's centre). None
passing, or two of similar size (the second at least half the first), reports the marker lost.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim.vision.components import regions
from surgisim.vision.spots import Blob


@dataclass(frozen=True)
class ColourMarker:
    hue: int                      # OpenCV hue 0-179 (green 60, cyan 90, blue 120)
    hue_tol: int = 12
    min_saturation: int = 120
    min_value: int = 60
    min_area_px: int = 6
    max_area_px: int = 5000
    max_elongation: float = 2.5


def colour_marker(hue: int, limits) -> ColourMarker:
    """The marker of this hue with a scenario's colour limits (a sections.ColourVision table)."""
    return ColourMarker(hue, limits.hue_tol, limits.min_saturation, limits.min_value, limits.min_area_px,
                        limits.max_area_px, limits.max_elongation)


def hue_mask(hsv: np.ndarray, marker: ColourMarker) -> np.ndarray:
    """uint8 mask (0/255) of the pixels of the marker's colour, hue wrapping around 0/180."""
    lo, hi = marker.hue - marker.hue_tol, marker.hue + marker.hue_tol
    floor = (marker.min_saturation, marker.min_value)
    mask = cv2.inRange(hsv, (max(lo, 0), *floor), (min(hi, 179), 255, 255))
    if lo < 0:
        mask |= cv2.inRange(hsv, (180 + lo, *floor), (179, 255, 255))
    if hi > 179:
        mask |= cv2.inRange(hsv, (0, *floor), (hi - 180, 255, 255))
    return mask


def find_marker(hsv: np.ndarray, marker: ColourMarker) -> Blob | None:
    """The marker's blob in an HSV image, or None when absent, rejected or ambiguous."""
    found = regions(hue_mask(hsv, marker))
    h, w = hsv.shape[:2]
    passed = []
    for i, ((x, y, bw, bh, area), (u, v)) in enumerate(zip(found.stats.tolist(), found.centroids.tolist()), start=1):
        if not marker.min_area_px <= area <= marker.max_area_px:
            continue
        ys, xs = np.nonzero(found.window(i, x, y, x + bw, y + bh))
        ev = np.linalg.eigvalsh(np.cov(np.vstack([xs, ys]))) if area > 2 else np.ones(2)
        elongation = float(np.sqrt(ev[1] / ev[0])) if ev[0] > 1e-9 else np.inf
        clipped = x == 0 or y == 0 or x + bw == w or y + bh == h
        blob = Blob(u, v, int(area), elongation, bool(clipped))
        if blob.fits(marker.min_area_px, marker.max_area_px, marker.max_elongation):
            passed.append(blob)
    passed.sort(key=lambda b: -b.area)
    if not passed or (len(passed) > 1 and passed[1].area >= 0.5 * passed[0].area):
        return None
    return passed[0]
