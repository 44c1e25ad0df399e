"""Image-based servoing of points by a free-flying camera, in closed form (no rendering).

The set-up of ViSP's IBVS tutorials (tutorial-ibvs-4pts*.cpp): eye-in-hand, interaction matrix
from the current features with the exact depth, v_c = -lambda(e1) e1 with e1 = L^+ e, the
camera moved by its twist for one sampling period (wMc <- wMc exp(v_c dt), v_c = [v; w] in the
camera frame), stopping when the sum of squared errors (normalized coordinates) falls below a
threshold. Iteration k computes the error and the command; the count is the k at which the
error first meets the threshold, as ViSP prints it.
"""
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from surgisim.features.point import interaction_normalized


@dataclass(frozen=True)
class PointsServoResult:
    iterations: int | None        # None: no convergence within max_iterations
    errors: np.ndarray            # (k, 2n) feature errors per iteration
    velocities: np.ndarray        # (k, 6) camera twists [v; w], m/s and rad/s


def normalized_points(cMo: pin.SE3, oP: np.ndarray) -> np.ndarray:
    """(n, 3) camera-frame coordinates of object points oP (n, 3)."""
    return np.array([cMo.act(p) for p in oP])


def servo_points(oP: np.ndarray, cMo: pin.SE3, cdMo: pin.SE3, gain, dt: float = 0.04,
                 stop_sse: float = 1e-4, max_iterations: int = 5000) -> PointsServoResult:
    """Servo the camera from cMo until the points' image matches their image from cdMo."""
    s_star = np.concatenate([p[:2] / p[2] for p in normalized_points(cdMo, oP)])
    wMc, wMo = pin.SE3.Identity(), cMo
    errors, velocities = [], []
    for k in range(max_iterations):
        cP = normalized_points(wMc.inverse() * wMo, oP)
        e = np.concatenate([p[:2] / p[2] for p in cP]) - s_star
        L = np.vstack([interaction_normalized(p[0] / p[2], p[1] / p[2], p[2]) for p in cP])
        e1 = np.linalg.pinv(L) @ e
        v = -gain(e1) * e1
        errors.append(e)
        velocities.append(v)
        if e @ e < stop_sse:
            return PointsServoResult(k, np.array(errors), np.array(velocities))
        wMc = wMc * pin.exp6(pin.Motion(v * dt))
    return PointsServoResult(None, np.array(errors), np.array(velocities))
