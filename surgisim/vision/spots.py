"""Bright-spot detection in a rendered RGB image with OpenCV.

Threshold the grey image, label connected components, keep those whose area and shape fit a
laser spot (a compact, roundish blob), and return their sub-pixel centroids. A specular streak
passes the threshold but is long and thin (elongation test); a large glare fails the area test.
Pixels: origin at the top-left pixel's centre, u right, v down.
"""
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SpotDetectorParams:
    threshold: int = 200          # grey level (0-255) a spot pixel must exceed
    min_area_px: int = 6
    max_area_px: int = 2000
    max_elongation: float = 2.0   # ratio of the blob's principal axes (1 = round)


@dataclass(frozen=True)
class Blob:
    """A connected bright region: weighted centroid (px), area (px), elongation (>= 1)."""

    u: float
    v: float
    area: int
    elongation: float

    @property
    def uv(self) -> np.ndarray:
        return np.array([self.u, self.v])


@dataclass(frozen=True)
class SpotDetection:
    """The spot (or None), and every blob the shape tests rejected (for recordings)."""

    spot: Blob | None
    rejected: tuple[Blob, ...]
    status: str  # "found", "not found" or "ambiguous"


def bright_blobs(grey: np.ndarray, threshold: int) -> list[Blob]:
    """Every 8-connected region brighter than threshold, with intensity-weighted moments."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats((grey > threshold).astype(np.uint8), connectivity=8)
    blobs = []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        roi = labels[y:y + h, x:x + w] == k
        weight = np.where(roi, grey[y:y + h, x:x + w].astype(np.float64) - threshold, 0.0)
        vs, us = np.mgrid[y:y + h, x:x + w]
        m = weight.sum()
        u, v = (weight * us).sum() / m, (weight * vs).sum() / m
        # Shape from the unweighted second moments of the region.
        du, dv = us[roi] - us[roi].mean(), vs[roi] - vs[roi].mean()
        cov = np.array([[du @ du, du @ dv], [du @ dv, dv @ dv]]) / area + np.eye(2) / 12.0
        lo, hi = np.linalg.eigvalsh(cov)
        blobs.append(Blob(float(u), float(v), int(area), float(np.sqrt(hi / lo))))
    return blobs


def detect_spot(rgb: np.ndarray, params: SpotDetectorParams) -> SpotDetection:
    """Find the one laser spot in an RGB image; two or more candidates make it ambiguous (lost)."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    accepted, rejected = [], []
    for b in bright_blobs(grey, params.threshold):
        ok = params.min_area_px <= b.area <= params.max_area_px and b.elongation <= params.max_elongation
        (accepted if ok else rejected).append(b)
    if len(accepted) == 1:
        return SpotDetection(accepted[0], tuple(rejected), "found")
    return SpotDetection(None, tuple(rejected + accepted), "not found" if not accepted else "ambiguous")
