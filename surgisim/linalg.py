"""Small linear-algebra helpers shared by kinematics and control."""
import math

import numpy as np
import pinocchio as pin


def damped_pinv(J: np.ndarray, eps: float = 1e-2, mu_max: float = 1e-1) -> np.ndarray:
    """Pseudo-inverse damped only near singularities (Maciejewski & Klein's numerical filtering).

    J^T (J J^T + mu^2 I)^-1 with mu^2 = (1 - (s_min / (eps s_max))^2) (mu_max s_max)^2 when the
    smallest singular value s_min < eps s_max, and mu = 0 (the exact pseudo-inverse) otherwise.
    Relative to the largest singular value s_max, so it is the same for matrices in rad/s and in
    px/rad. For a tall J (more features than inputs) it is the least-squares inverse.
    """
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    s_max, s_min = s[0], s[-1]
    mu2 = 0.0 if s_min >= eps * s_max else (1.0 - (s_min / (eps * s_max)) ** 2) * (mu_max * s_max) ** 2
    # V diag(s / (s^2 + mu^2)) U^T: J^T (J J^T + mu^2 I)^-1 for wide J, and valid for tall J too
    return (Vt.T * (s / (s * s + mu2))) @ U.T


def cross3(a, b) -> np.ndarray:
    """a x b of two 3-vectors (numpy.cross is about 10x slower on them: it runs in every frame's lights)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def norm3(v: np.ndarray) -> float:
    """np.linalg.norm of a 3-vector, the same bits, without its per-call overhead (lights are
    posed every frame)."""
    return math.sqrt(v @ v)


def dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The dot products of a's and b's last axes, the leading axes broadcast (einsum: one pass,
    where np.sum(a * b, axis=-1) makes the product array first)."""
    return np.einsum("...k,...k->...", a, b)


def frame(x, y, z, origin) -> np.ndarray:
    """4x4 transform whose rotation has columns x, y, z, its translation origin (homogeneous
    without np.column_stack's overhead)."""
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = x, y, z, origin
    return M


def homogeneous(R: np.ndarray, t) -> np.ndarray:
    """4x4 transform from a rotation matrix and a translation."""
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = t
    return M


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation from roll-pitch-yaw, radians (URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    return pin.rpy.rpyToMatrix(*map(float, rpy))
