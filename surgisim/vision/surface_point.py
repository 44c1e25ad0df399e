"""The target point on the organ from what the instrument and the fixed camera measure (world
frame, metres; Krupa's laser-pointing instrument and Ginhoux's heart tracking, seed 003).

The beam leaves the tip p along the shaft axis a (unit; the encoders through the holder's model).
Its tissue point P is where the calibrated camera (centre c, rotation wRc, intrinsics) sees the
spot centre: the point of the beam's line nearest that pixel's ray (a triangulation whose
baseline is the angle between the beam and the ray). The camera sees the target mark at pixel
s, on its ray c + lambda r; the target T is where that ray crosses the tissue's tangent plane
through P, normal n:
    T = c + r n.(P - c) / n.r,
exact when the beam is on the mark (P = T), off by about the curvature times |P - T|^2 / 2
otherwise. n comes from plane_normal() over beam points swept across the still tissue (the
identification moves); a plane normal to the beam would err by the tissue's slope times |P - T|.
"""
import numpy as np

from surgisim.camera.model import Intrinsics


def ray(wMc: np.ndarray, intrinsics: Intrinsics, px) -> np.ndarray:
    """The viewing direction (world, not normalised) of pixel px."""
    return wMc[:3, :3] @ np.append(intrinsics.normalized(np.asarray(px, dtype=float)), 1.0)


def beam_point(wMc: np.ndarray, intrinsics: Intrinsics, spot_px, wMtip: np.ndarray) -> np.ndarray:
    """P (m, world): the point of the beam (tip wMtip, along its z axis) nearest the spot's ray."""
    p, a, c, r = wMtip[:3, 3], wMtip[:3, 2], wMc[:3, 3], ray(wMc, intrinsics, spot_px)
    w, b, rr = p - c, float(a @ r), float(r @ r)
    return p + a * (b * float(r @ w) - rr * float(a @ w)) / (rr - b * b)


def target_point(wMc: np.ndarray, intrinsics: Intrinsics, mark_px, P: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """T (m, world): the mark's camera ray through the plane at P of the given normal."""
    r, c = ray(wMc, intrinsics, mark_px), wMc[:3, 3]
    return c + r * float(normal @ (P - c)) / float(normal @ r)


def plane_normal(points: np.ndarray, min_spread_m: float = 2e-4) -> np.ndarray | None:
    """Unit normal of the plane fitted to points (n, 3) (least squares: the smallest singular
    direction about their centroid), or None when they do not spread min_spread_m (RMS) along
    two directions."""
    points = np.asarray(points, dtype=float)
    if len(points) < 3:
        return None
    _, s, Vt = np.linalg.svd(points - points.mean(axis=0), full_matrices=False)
    if s[1] / np.sqrt(len(points)) < min_spread_m:
        return None
    return Vt[2]
