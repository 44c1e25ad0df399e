"""8-connected regions of a binary mask with OpenCV, labelled in the box of its set pixels only.

OpenCV's component statistics cost a fixed time per pixel of the image, whatever it holds, and
a frame's lights, spots and marks cover a small part of it (BENCHMARKS.md, stop 29). The box is grown by `margin` pixels (a
caller's windows around its regions stay inside it) and starts on even pixels, so that the
labelling's 2x2 blocks, and so the regions' order, are the whole image's. Statistics and
centroids come in the whole image's pixels, the centroids to the bit: OpenCV's are an integer
sum over the area, recovered from the box's and shifted exactly.

OpenCV runs in one thread in every surgisim process (surgisim/__init__.py says why).
"""
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Regions:
    labels: np.ndarray      # int32 labels (0: none, k: region k) of the box's pixels
    origin: tuple           # (x, y): the image pixel at the box's top-left corner
    stats: np.ndarray       # (n, 5) int: x, y, width, height, area of regions 1..n (image pixels)
    centroids: np.ndarray   # (n, 2): u, v of their pixels' mean (image pixels)

    def window(self, k: int, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """uint8 mask (0/1) of region k (1-based) in the image window [x0, x1) x [y0, y1)."""
        ox, oy = self.origin
        return (self.labels[y0 - oy:y1 - oy, x0 - ox:x1 - ox] == k).view(np.uint8)


def regions(mask: np.ndarray, margin: int = 0) -> Regions:
    """The 8-connected regions of a uint8 mask's non-zero pixels (module docstring)."""
    H, W = mask.shape
    bx, by, bw, bh = cv2.boundingRect(mask)
    if bw == 0:
        return Regions(np.zeros((0, 0), np.int32), (0, 0), np.zeros((0, 5), int), np.zeros((0, 2)))
    ox, oy = max(bx - margin, 0) & ~1, max(by - margin, 0) & ~1
    _, labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask[oy:min(by + bh + margin, H), ox:min(bx + bw + margin, W)], connectivity=8)
    stats, area = stats[1:], stats[1:, 4:5]
    sums = np.rint(centroids[1:] * area) + area * np.array([ox, oy])    # integers, exact in doubles
    return Regions(labels, (ox, oy), stats + [ox, oy, 0, 0, 0], sums / area)
