"""Pinhole camera model: intrinsics, projection, and the OpenGL matrices PyBullet renders with.

Image convention: origin at the top-left pixel's centre, u to the right, v down, pixels.
Camera frame c as OpenCV: z along the optical axis, x right, y down, metres.
The projection matrix is derived from K (never the other way round) so that a 3D point projected
by K lands on the rendered pixel (seed 003 "Camera projection model": z [u v 1]^T = K cP).
"""
from dataclasses import dataclass

import numpy as np

# OpenGL cameras look down -z with y up; OpenCV's look down +z with y down.
_GL_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels, and the image size."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, cP: np.ndarray) -> np.ndarray:
        """Pixel (u, v) of points cP (..., 3) in the camera frame; z must be > 0."""
        cP = np.asarray(cP, dtype=float)
        return np.stack([self.fx * cP[..., 0] / cP[..., 2] + self.cx,
                         self.fy * cP[..., 1] / cP[..., 2] + self.cy], axis=-1)

    def project_world(self, wMc: np.ndarray, wP: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) of world points wP (..., 3) seen by this camera at pose wMc (world, m);
        nan behind the camera or out of view. Poses stacked (..., 4, 4): one per leading index of
        points (..., m, 3)."""
        wP = np.asarray(wP, dtype=float)
        if wMc.ndim == 2:
            cP = (wP - wMc[:3, 3]) @ wMc[:3, :3]                       # the rigid inverse, row by row
        else:
            cP = (wP - wMc[..., None, :3, 3]) @ wMc[..., :3, :3]
        front = cP[..., 2] > 0
        uv = self.project(np.where(front[..., None], cP, 1.0))
        return np.where((front & self.contains(uv))[..., None], uv, np.nan)

    def normalized(self, uv: np.ndarray) -> np.ndarray:
        """Normalized image coordinates (x, y) = ((u - cx) / fx, (v - cy) / fy)."""
        uv = np.asarray(uv, dtype=float)
        return np.stack([(uv[..., 0] - self.cx) / self.fx, (uv[..., 1] - self.cy) / self.fy], axis=-1)

    def contains(self, uv: np.ndarray) -> np.ndarray:
        """True where pixels uv (..., 2) lie inside the image (pixel centres 0 .. width-1); False
        for nan."""
        uv = np.asarray(uv, dtype=float)
        u, v = uv[..., 0], uv[..., 1]
        return (-0.5 <= u) & (u < self.width - 0.5) & (-0.5 <= v) & (v < self.height - 0.5)


def gl_projection(intr: Intrinsics, near: float, far: float) -> np.ndarray:
    """4x4 OpenGL projection matrix equivalent to K for a width x height viewport.

    PyBullet's tiny renderer samples pixel (i, j) at integer raster coordinates and flips rows,
    so NDC maps to pixels as u = (x_ndc + 1) W / 2 and v = (1 - y_ndc) H / 2 - 1 (measured: a
    box's corners land on K's projection to 1e-6 px, tests/test_camera.py). Solving with
    u = fx X / Z + cx, v = fy Y / Z + cy, x_ndc = (P00 X - P02 Z) / Z, y_ndc = (-P11 Y - P12 Z) / Z.
    """
    w, h = intr.width, intr.height
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * intr.fx / w
    P[0, 2] = 1.0 - 2.0 * intr.cx / w
    P[1, 1] = 2.0 * intr.fy / h
    P[1, 2] = 2.0 * (intr.cy + 1.0) / h - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P


def gl_view(wMc: np.ndarray) -> np.ndarray:
    """4x4 OpenGL view matrix (world -> GL eye) of a camera whose pose in the world is wMc."""
    return _GL_FROM_CV @ np.linalg.inv(wMc)


def column_major(M: np.ndarray) -> list:
    """Flatten a 4x4 matrix the way PyBullet's getCameraImage expects (column-major)."""
    return M.T.reshape(-1).tolist()
