"""Small linear-algebra helpers shared by kinematics and control."""
import numpy as np


def damped_pinv(J: np.ndarray, eps: float = 1e-2, mu_max: float = 1e-1) -> np.ndarray:
    """Pseudo-inverse damped only near singularities (Maciejewski & Klein's numerical filtering).

    J^T (J J^T + mu^2 I)^-1 with mu^2 = (1 - (s_min / eps)^2) mu_max^2 when the smallest singular
    value s_min < eps, and mu = 0 (the exact pseudo-inverse) otherwise.
    """
    s_min = np.linalg.svd(J, compute_uv=False)[-1]
    mu2 = 0.0 if s_min >= eps else (1.0 - (s_min / eps) ** 2) * mu_max**2
    return J.T @ np.linalg.inv(J @ J.T + mu2 * np.eye(J.shape[0]))


def homogeneous(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 transform from a rotation matrix and a translation."""
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = t
    return M


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation from roll-pitch-yaw (URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)), radians."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx
