"""Bright-spot detection in a rendered RGB image with OpenCV.

Threshold the grey image, label connected components, keep those whose area and shape fit a
laser spot (a compact, roundish blob, not cut by the image border), and return their sub-pixel
centroids. A specular streak
passes the threshold but is long and thin (elongation test); a large glare fails the area test.
Pixels: origin at the top-left pixel's centre, u right, v down.
"""
import math
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim.fields import integer, num
from surgisim.vision.components import regions
from surgisim.parts import Measurement


_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
_SQUARE = np.ones((3, 3), np.uint8)


@dataclass(frozen=True)
class SpotDetectorParams:
    threshold: int = 200          # grey level (0-255) a spot pixel must exceed
    min_area_px: int = 6
    max_area_px: int = 2000
    max_elongation: float = 2.0   # ratio of the blob's principal axes (1 = round)


@dataclass(frozen=True)
class Blob:
    """A connected bright region: weighted centroid (px), area (px), elongation (>= 1), and whether
    the image border cuts it (its centroid is then biased)."""

    u: float
    v: float
    area: int
    elongation: float
    clipped: bool = False

    @property
    def uv(self) -> np.ndarray:
        return np.array([self.u, self.v])

    def fits(self, min_area_px: int, max_area_px: int, max_elongation: float) -> bool:
        """The area and shape tests a spot or marker must pass, and not cut by the border."""
        return min_area_px <= self.area <= max_area_px and self.elongation <= max_elongation and not self.clipped


@dataclass(frozen=True)
class SpotDetection:
    """The spot (or None), and every blob the shape tests rejected (for recordings)."""

    spot: Blob | None
    rejected: tuple[Blob, ...]
    status: str  # "found", "not found" or "ambiguous"


def bright_blobs(grey: np.ndarray, threshold: int) -> list[Blob]:
    """Every 8-connected region of a uint8 grey image brighter than threshold, with a sub-pixel
    centroid.

    The centroid weighs the region grown by one pixel with its brightness above the local
    background (the median of a ring around it), so the partly lit edge pixels that the
    threshold cut off still count (the region's plain centroid where nothing stands above that
    background), and a region's shape comes from its second moments. (Per frame and per blob:
    written with few calls, OpenCV's moments for the sums; the regions labelled in the box of
    the bright pixels, vision/components.py.)
    """
    found = regions(cv2.threshold(grey, threshold, 1, cv2.THRESH_BINARY)[1], margin=3)   # 1 where > threshold
    H, W = grey.shape
    blobs = []
    for k, (x, y, w, h, area) in enumerate(found.stats.tolist(), start=1):
        x0, y0, x1, y1 = max(x - 3, 0), max(y - 3, 0), min(x + w + 3, W), min(y + h + 3, H)
        region = found.window(k, x0, y0, x1, y1)
        grown = cv2.dilate(region, _CROSS)
        ring = cv2.dilate(region, _SQUARE, iterations=3) > grown
        patch = grey[y0:y1, x0:x1]
        around = patch[ring]
        background = _median(around) if around.size else float(threshold)
        lit = cv2.moments(np.maximum(patch - background, 0.0) * grown)
        shape = cv2.moments(region, binaryImage=True)
        centre = lit if lit["m00"] > 0 else shape   # the ring brighter than the region (noise, a neighbour): no weight
        u, v = x0 + centre["m10"] / centre["m00"], y0 + centre["m01"] / centre["m00"]
        clipped = x == 0 or y == 0 or x + w == W or y + h == H
        blobs.append(Blob(u, v, area, _elongation(shape["mu20"] / area + _PIXEL_VARIANCE, shape["mu11"] / area,
                                                  shape["mu02"] / area + _PIXEL_VARIANCE), clipped))
    return blobs


# A uniform pixel's own second moment (px^2), on both axes.
_PIXEL_VARIANCE = 1.0 / 12.0


def _elongation(a: float, b: float, c: float) -> float:
    """Ratio of the principal axes of the second moments [[a, b], [b, c]] (px^2): the square root
    of the ratio of their eigenvalues, in closed form."""
    mean, radius = (a + c) / 2, math.hypot((a - c) / 2, b)
    return math.sqrt((mean + radius) / (mean - radius))


def _median(values: np.ndarray) -> float:
    """np.median of a 1-D array of grey levels (the middle one, or the mean of the middle two),
    without its per-call overhead."""
    ordered = np.sort(values).tolist()
    middle = len(ordered) // 2
    return float(ordered[middle]) if len(ordered) % 2 else (ordered[middle - 1] + ordered[middle]) / 2


def detect_spot(rgb: np.ndarray, params: SpotDetectorParams) -> SpotDetection:
    """Find the one laser spot in an RGB image; two or more candidates make it ambiguous (lost)."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    accepted, rejected = [], []
    for b in bright_blobs(grey, params.threshold):
        ok = b.fits(params.min_area_px, params.max_area_px, params.max_elongation)
        (accepted if ok else rejected).append(b)
    if len(accepted) == 1:
        return SpotDetection(accepted[0], tuple(rejected), "found")
    return SpotDetection(None, tuple(rejected + accepted), "not found" if not accepted else "ambiguous")


class SpotPerception:
    """The laser spot of a delivered frame as the measurement "spot" (pixels; None when no spot or
    several), the detection kept as its detail (a part, parts.py: `[vision] perception`)."""

    @dataclass(frozen=True)
    class Params:
        threshold: int = integer(200, lo=1, hi=254)     # grey level a spot pixel must exceed
        min_area_px: int = integer(6, lo=1)
        max_area_px: int = integer(2000, lo=1)
        max_elongation: float = num(2.0, lo=1.0)        # ratio of the blob's principal axes

    def __init__(self, params: Params, context=None):
        self.params = SpotDetectorParams(params.threshold, params.min_area_px, params.max_area_px,
                                         params.max_elongation)

    def perceive(self, frame) -> Measurement:
        det = detect_spot(frame.image, self.params)
        return Measurement(frame.stamp, frame.encoders, {"spot": det.spot.uv if det.spot is not None else None}, det)
