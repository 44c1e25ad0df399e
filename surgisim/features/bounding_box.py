"""Bounding-box features of an object's image (Berry, Martinet & Gallice, seed 002: Sec. 2.1,
Figs. 3-4 and 11; interaction matrices from eq. (1) and eq. (3)).

Normalized image coordinates (x = X/Z, y = Y/Z; camera frame as OpenCV). s = (x_c, y_c, L_L):
the centre of the box that frames the object, x_c = (x_min + x_max) / 2,
y_c = (y_min + y_max) / 2, and the length L_L = t_max - t_min of the object's projection on the
axis Delta at angle beta from the x axis, t = x cos(beta) + y sin(beta).

Each is set by extreme points of the object, which stay the same scene points under a small
camera motion, so s_dot = L v_c (v_c = [v; w], camera frame) with
  L_xc = (x row of L_p(p_xmin) + x row of L_p(p_xmax)) / 2, L_p the point matrix (eq. 1) at that
  extreme point's depth, likewise L_yc from the y extremes, and L_{L_L} the projected-length
  matrix of the segment from p_tmin to p_tmax (eq. 3, features/segment.py).
Where the object has an edge along an extreme direction the extreme is not unique and s is only
one-sided differentiable; the first extreme point found gives one side's derivative. With no 3D
model, pass one depth for all extremes (Berry's navigation task takes z_a = z_b = z*).
"""
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim.camera.model import Intrinsics
from surgisim.features.point import interaction_normalized
from surgisim.features.segment import interaction_projected_length, segment


@dataclass(frozen=True)
class BoundingBox:
    """The object's extreme image points (6, 2), normalized, in the order x-min, x-max, y-min,
    y-max, t-min, t-max, and the projection axis' angle beta (rad)."""

    extremes: np.ndarray
    beta: float

    @property
    def value(self) -> np.ndarray:
        """s = (x_c, y_c, L_L)."""
        e = self.extremes
        u = np.array([np.cos(self.beta), np.sin(self.beta)])
        return np.array([(e[0, 0] + e[1, 0]) / 2, (e[2, 1] + e[3, 1]) / 2, u @ (e[5] - e[4])])


def extreme_indices(xy: np.ndarray, beta: float) -> np.ndarray:
    """Indices (6,) into xy (n, 2) of the points with min x, max x, min y, max y, min t, max t."""
    t = xy @ np.array([np.cos(beta), np.sin(beta)])
    return np.array([xy[:, 0].argmin(), xy[:, 0].argmax(), xy[:, 1].argmin(), xy[:, 1].argmax(),
                     t.argmin(), t.argmax()])


def bounding_box(xy: np.ndarray, beta: float) -> BoundingBox:
    """Bounding box of normalized image points xy (n, 2)."""
    xy = np.asarray(xy, dtype=float)
    return BoundingBox(xy[extreme_indices(xy, beta)], beta)


def bounding_box_from_mask(mask: np.ndarray, intr: Intrinsics, beta: float) -> BoundingBox:
    """Bounding box of the nonzero pixels of mask (H, W), extremes at pixel centres.

    The extremes of a pixel set are vertices of its outer contours (cv2.findContours keeps the
    ends of straight runs), so only those are searched. Pixel centres lie inside the object's
    outline, so L_L reads short of the outline's (tests/test_features_berry.py; the
    measured range in docs/tasks/berry.md), a bias that s and s* share."""
    contours, _ = cv2.findContours(np.asarray(mask, dtype=np.uint8), cv2.RETR_EXTERNAL,
                                   cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        raise ValueError("empty mask")
    return bounding_box(intr.normalized(np.concatenate(contours).reshape(-1, 2)), beta)


def interaction_bounding_box(box: BoundingBox, Z) -> np.ndarray:
    """3x6 interaction matrix of box.value; Z: the extremes' depths (6,), or one depth (m)."""
    Z = np.broadcast_to(np.asarray(Z, dtype=float), (6,))
    e = box.extremes
    Lp = [interaction_normalized(x, y, z) for (x, y), z in zip(e, Z)]
    return np.vstack([(Lp[0][0] + Lp[1][0]) / 2, (Lp[2][1] + Lp[3][1]) / 2,
                      interaction_projected_length(segment(e[5], e[4]), Z[5], Z[4], box.beta)])
