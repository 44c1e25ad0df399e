"""Image-based visual servoing of one image point through the fulcrum holder.

Seed 003 "Control of the position of the spot": s_dot = k (s* - s) = J_w w*, with the 2-DOF
input w* = (w_x, w_y); the 4-DOF variant commands the whole feasible twist (w_x, w_y, w_z, v_z)
with the minimum-norm solution (v_z weighted by the depth estimate). The image Jacobian is J = L H, with L the pixel point
interaction matrix (features/point.py) at the current, desired or mean feature and a depth
*estimate* (a parameter, possibly wrong), and H the feasible-twist basis computed from the joint
encoders (kinematics/rcm.py). The law sees only the measured pixel, the encoders and calibration.
"""
from dataclasses import dataclass

import numpy as np

from surgisim.camera.model import Intrinsics
from surgisim.features.point import interaction_pixel
from surgisim.kinematics.rcm import FulcrumHolder
from surgisim.linalg import damped_pinv


@dataclass(frozen=True)
class PointServoParams:
    gain: float               # lambda, 1/s
    dof: int                  # 2: (w_x, w_y); 4: (w_x, w_y, w_z, v_z)
    interaction: str          # "current", "desired" or "mean"
    depth_m: float            # estimated depth Z of the point in the camera frame
    desired_px: np.ndarray    # s*, pixels


class PointIBVS:
    """q_dot = J_op^-1 W with W = -lambda J^+ (s - s*), J = L(s, Z_hat) H(q)."""

    def __init__(self, params: PointServoParams, holder: FulcrumHolder, calibration: Intrinsics):
        self.params = params
        self.holder = holder
        self.calibration = calibration

    def interaction(self, s: np.ndarray) -> np.ndarray:
        """2x6 pixel interaction matrix (camera twist [v; w] in the camera frame) at the chosen
        feature, with the depth estimate and the calibration intrinsics."""
        p, K = self.params, self.calibration
        if p.interaction == "current":
            return interaction_pixel(s, p.depth_m, K)
        if p.interaction == "desired":
            return interaction_pixel(p.desired_px, p.depth_m, K)
        return 0.5 * (interaction_pixel(s, p.depth_m, K) + interaction_pixel(p.desired_px, p.depth_m, K))

    def command(self, s: np.ndarray | None, q: np.ndarray) -> np.ndarray:
        """Joint rates from the measured feature s (pixels) and encoders q; zeros when s is lost."""
        if s is None:
            return np.zeros(len(q))
        e = s - self.params.desired_px
        Jc, Jop = self.holder.jacobians(q)
        J = self.interaction(s) @ Jc @ np.linalg.inv(Jop)  # L H: pixels per feasible twist
        W = np.zeros(4)
        if self.params.dof == 2:
            W[:2] = -self.params.gain * damped_pinv(J[:, :2]) @ e
        else:
            # Minimum norm in (w, v_z / Z_hat): the insertion rate counted in rad/s at the target's
            # depth, so the solution does not favour the (numerically cheap) translation.
            S = np.diag([1.0, 1.0, 1.0, self.params.depth_m])
            W = -self.params.gain * S @ damped_pinv(J @ S) @ e
        return damped_pinv(Jop) @ W
