"""Image-based servoing of points by a free-flying camera, in closed form (no rendering).

The set-up of ViSP's IBVS tutorials (tutorial-ibvs-4pts*.cpp): eye-in-hand, v_c = -lambda(e1) e1
with e1 = L^+ e, the camera moved by its twist for one sampling period (wMc <- wMc exp(v_c dt),
v_c = [v; w] in the camera frame), stopping when the sum of squared errors (normalized
coordinates) falls below a threshold. Iteration k computes the error and the command; the count
is the k at which the error first meets the threshold, as ViSP prints it.

L is the current points' interaction matrix with their exact depths ("current"), the desired
image's, computed once beforehand ("desired"; seed 004, "First order approximation": L_F can be
computed beforehand), or their mean; its pseudo-inverse (singular values below rcond times the largest dropped, ViSP's 1e-6 by
default) or its transpose. The twist can be saturated as vpSimulatorCamera does (control/law.py
saturate_twist; off by default). delay holds each command back that many sampling periods before it acts,
the one-frame delay of seed 004's discrete-time 2D loop (section 3.1.3).
"""
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from surgisim.control.law import INTERACTIONS, INVERSES, PINV_RCOND, SmoothStart, pinv, saturate_twist
from surgisim.features.point import interaction_normalized


@dataclass(frozen=True)
class PointsServoResult:
    iterations: int | None        # None: no convergence within max_iterations
    errors: np.ndarray            # (k, 2n) feature errors per iteration (normalized coordinates)
    velocities: np.ndarray        # (k, 6) camera twists [v; w] commanded (after saturation), m/s and rad/s
    cMo: list                     # camera pose (object in camera frame) per iteration, pin.SE3


def camera_points(cMo: pin.SE3, oP: np.ndarray) -> np.ndarray:
    """(n, 3) camera-frame coordinates of object points oP (n, 3)."""
    return oP @ cMo.rotation.T + cMo.translation


def image_points(cP: np.ndarray) -> np.ndarray:
    """Stacked normalized image points (x1, y1, x2, y2, ...) of camera-frame points cP (n, 3)."""
    return (cP[:, :2] / cP[:, 2:]).ravel()


def points_interaction(cP: np.ndarray) -> np.ndarray:
    """(2n, 6) stacked normalized interaction matrices of camera-frame points cP (n, 3)."""
    return np.vstack([interaction_normalized(X / Z, Y / Z, Z) for X, Y, Z in cP])


def servo_points(oP: np.ndarray, cMo: pin.SE3, cdMo: pin.SE3, gain, dt: float = 0.04,
                 stop_sse: float = 1e-4, max_iterations: int = 5000, interaction: str = "current",
                 delay: int = 0, inverse: str = "pinv", smooth_start: SmoothStart | None = None,
                 rcond: float | None = PINV_RCOND, max_speed: float = 0.0, max_rate: float = 0.0) -> PointsServoResult:
    """Servo the camera from cMo until the points' image matches their image from cdMo.

    gain: a function of e1 = L^+ e (control/gains.py). interaction: L at the "current" points,
    the "desired" ones, or their "mean" (Malis's choice). inverse: "pinv", or "transpose"
    (e1 = L^T e). smooth_start: ViSP's fade of the initial velocity (control/law.py). rcond: the
    pseudo-inverse's relative singular-value cut-off (None: numpy's default). max_speed (m/s),
    max_rate (rad/s): vpSimulatorCamera's whole-twist saturation per component (0: none). Stops early
    (iterations None) if a point gets behind the camera.
    """
    if interaction not in INTERACTIONS or inverse not in INVERSES:
        raise ValueError(f"interaction: one of {INTERACTIONS}, inverse: one of {INVERSES}; "
                         f"got {interaction!r}, {inverse!r}")
    cdP = camera_points(cdMo, oP)
    s_star = image_points(cdP)
    L_star = points_interaction(cdP)
    pending = deque([np.zeros(6)] * delay)
    errors, velocities, poses = [], [], []
    v0 = gain0 = None
    for k in range(max_iterations):
        cP = camera_points(cMo, oP)
        if np.any(cP[:, 2] <= 0):
            break
        e = image_points(cP) - s_star
        L = {"current": lambda: points_interaction(cP), "desired": lambda: L_star,
             "mean": lambda: 0.5 * (points_interaction(cP) + L_star)}[interaction]()
        e1 = L.T @ e if inverse == "transpose" else pinv(L, rcond) @ e
        g = gain(e1)
        v = -g * e1
        if smooth_start is not None:
            if v0 is None:
                v0, gain0 = v, g
            v = smooth_start(v, v0, k * dt, g, gain0)
        v = saturate_twist(v, max_speed, max_rate)
        errors.append(e)
        velocities.append(v)
        poses.append(cMo)
        if e @ e < stop_sse:
            return PointsServoResult(k, np.array(errors), np.array(velocities), poses)
        pending.append(v)
        # the camera moves by the twist for dt: cMo <- (exp(v dt))^-1 cMo
        cMo = pin.exp6(pin.Motion(pending.popleft() * dt)).inverse() * cMo
    return PointsServoResult(None, np.array(errors), np.array(velocities), poses)


@dataclass(frozen=True)
class LookThenMoveResult:
    looks: int | None             # looks until the image error (px, RMS) met the tolerance; None: never
    errors_px: np.ndarray         # RMS pixel error at each look
    cMo: list                     # pose at each look


def look_then_move(oP: np.ndarray, cMo: pin.SE3, cdMo: pin.SE3, true_K, believed_K, estimate_pose,
                   tolerance_px: float = 0.1, max_looks: int = 20) -> LookThenMoveResult:
    """Static look-then-move (seed 004, "Indirect visual servoing"; Maurin's needle positioning:
    "eye to hand, 3D, indirect (look then move)"): look, estimate the pose from the pixels with the
    believed intrinsics (estimate_pose(oP, uv, K) -> cMo, vision/pose.py), move open loop by the
    displacement that estimate asks for, look again. With exact calibration one move lands; a
    calibration error leaves a residual that each new look shrinks. The pseudo-continuous mode is
    servo_points: a velocity updated at every frame.
    """
    uv_star = true_K.project(camera_points(cdMo, oP))
    errors, poses = [], []
    for look in range(max_looks):
        uv = true_K.project(camera_points(cMo, oP))
        errors.append(float(np.sqrt(np.mean(np.sum((uv - uv_star) ** 2, axis=1)))))
        poses.append(cMo)
        if errors[-1] < tolerance_px:
            return LookThenMoveResult(look, np.array(errors), poses)
        cMo_hat = estimate_pose(oP, uv, believed_K)
        cdMo_hat = estimate_pose(oP, uv_star, believed_K)   # where the goal image puts the object
        cMo = cdMo_hat * cMo_hat.inverse() * cMo              # the camera moves by cMcd_hat
    return LookThenMoveResult(None, np.array(errors), poses)
