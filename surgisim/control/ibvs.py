"""Image-based visual servoing of one image point through the fulcrum holder.

Seed 003 "Control of the position of the spot": s_dot = k (s* - s) = J_w w*, with the 2-DOF
input w* = (w_x, w_y); the 4-DOF variant commands the whole feasible twist (w_x, w_y, w_z, v_z)
with the minimum-norm solution (v_z weighted by the depth estimate). The image Jacobian is J = L H,
with L the pixel point's interaction matrix (features/point.py PixelPoint) at the current, desired
or mean feature (control/law.py task_function) and a depth *estimate* (a key, possibly wrong), and
H = J_c J_op^-1 the feasible-twist basis computed from the joint encoders (kinematics/rcm.py). The
law (control/law.py servo_velocity, damped inverse) sees only the measured pixel, the encoders and
the calibration.
"""
from dataclasses import dataclass

import numpy as np

from surgisim.control.law import servo_velocity, task_function
from surgisim.features.point import PixelPoint
from surgisim.fields import choice, integer, num
from surgisim.parts import ControlContext, Measurement


class PointIBVS:
    """q_dot = J_op^-1 W with W = -lambda J^+ (s - s*), J = L(s, Z_hat) H(q), on the feature
    `feature` of the measurement; None (hold still) when it is lost."""

    @dataclass(frozen=True)
    class Params:
        dof: int = integer(2, options=(2, 4))        # 2: (w_x, w_y); 4: (w_x, w_y, w_z, v_z)
        gain: float = num(2.5, lo=0.0)               # lambda, 1/s
        interaction: str = choice("current", "current", "desired", "mean")
        depth_m: float = num(0.05, lo=0.0, lo_open=True)   # estimated depth Z of the point

    def __init__(self, params: Params, context: ControlContext, feature: str = "spot"):
        self.params = params
        self.holder = context.model
        self.calibration = context.calibration
        self.feature = feature
        self.desired = PixelPoint(np.asarray(context.desired[feature]), params.depth_m, context.calibration)

    def command(self, t: float, measurement: Measurement | None, encoders: np.ndarray) -> np.ndarray | None:
        s = measurement.get(self.feature) if measurement is not None else None
        if s is None:
            return None
        p = self.params
        e, L = task_function([PixelPoint(s, p.depth_m, self.calibration)], [self.desired], p.interaction)
        Jc, Jop = self.holder.jacobians(encoders)
        J = L @ Jc @ np.linalg.inv(Jop)  # L H: pixels per feasible twist
        W = np.zeros(4)
        if p.dof == 2:
            W[:2] = servo_velocity(e, J[:, :2], p.gain, inverse="damped")
        else:
            # Minimum norm in (w, v_z / Z_hat): the insertion rate counted in rad/s at the target's
            # depth, so the solution does not favour the (numerically cheap) translation.
            S = np.diag([1.0, 1.0, 1.0, p.depth_m])
            W = S @ servo_velocity(e, J, p.gain, S, inverse="damped")
        return self.holder.joint_rates(encoders, W)
