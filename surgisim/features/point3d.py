"""3D point and depth features (Chaumette & Hutchinson 2006; ViSP's vpFeaturePoint3D and
vpFeatureDepth).

cP = (X, Y, Z): a point fixed in the scene, expressed in the camera frame (m). The camera twist
v_c = [v; w] (camera frame) moves it as cP_dot = -v - w x cP, so L = [-I3, [cP]x].
Depth feature s = log(Z / Z*): s_dot = [0, 0, -1/Z, -y, x, 0] v_c with (x, y) = (X/Z, Y/Z).
"""
import numpy as np


def skew(a: np.ndarray) -> np.ndarray:
    """[a]x, so that skew(a) @ b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def interaction_point3d(cP: np.ndarray) -> np.ndarray:
    """3x6 interaction matrix of a 3D point's camera-frame coordinates."""
    return np.hstack([-np.eye(3), skew(cP)])


def log_depth(cP: np.ndarray, Z_star: float) -> float:
    """Depth feature value log(Z / Z*) (dimensionless)."""
    return float(np.log(cP[2] / Z_star))


def interaction_log_depth(cP: np.ndarray) -> np.ndarray:
    """1x6 interaction matrix of log(Z / Z*)."""
    X, Y, Z = cP
    return np.array([[0.0, 0.0, -1.0 / Z, -Y / Z, X / Z, 0.0]])
