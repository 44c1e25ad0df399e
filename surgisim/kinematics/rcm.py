"""Fulcrum-constrained (remote centre of motion) laparoscope holder, modelled with Pinocchio.

The chain (robots/laparoscope_holder.urdf) is trocar_pitch -> trocar_yaw -> insertion -> roll,
every axis through the trocar point, so the shaft cannot leave the fulcrum. Its feasible twist,
expressed in the shaft-aligned tip frame, is W = (w_x, w_y, w_z, v_z) with the lateral tip
velocity fixed by the constraint, v_x = d w_y and v_y = -d w_x for the insertion depth d
(Krupa 2003; seed 003 "Kinematics in laparoscopic surgery": W_op = J_op(q, d) q_dot and
q_dot* = J_op^-1 W_op*).

Frames: w world, t trocar (the URDF root, placed in the world by wMt), tip the shaft's end after
roll, and a tool frame fixed to it (a camera c, or the instrument tip itself).
Twists are [v; w] in the local frame (Pinocchio's LOCAL), metres, radians, seconds.
"""
from pathlib import Path

import numpy as np
import pinocchio as pin

from surgisim.linalg import damped_pinv
from surgisim.quiet import quiet_c_output

JOINTS = ("trocar_pitch", "trocar_yaw", "insertion", "roll")
TIP_FRAME = "tip"
SHAFT_LINK = "shaft"
#: Rows of a LOCAL [v; w] Jacobian that make up the feasible twist (w_x, w_y, w_z, v_z).
FEASIBLE_ROWS = [3, 4, 5, 2]


class FulcrumHolder:
    """Kinematics of the 4-DOF holder: tool pose, Jacobians, the feasible-twist map.

    wMt places the URDF's root (the trocar frame) in the world; tool_offset (4x4), when given,
    moves the tool frame on its link, tool -> tool E (a believed hand-eye transform,
    calibration.py)."""

    def __init__(self, urdf: Path, tool_frame: str, wMt: np.ndarray, tool_offset: np.ndarray | None = None):
        with quiet_c_output():
            self.model = pin.buildModelFromUrdf(str(urdf))
        names = tuple(self.model.names[1:])
        if names != JOINTS:
            raise ValueError(f"{urdf}: expected joints {JOINTS}, found {names}")
        if not self.model.existFrame(tool_frame):
            frames = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
            raise ValueError(f"{urdf}: no frame {tool_frame!r} (links: {', '.join(frames)})")
        self.tool_id = self.model.getFrameId(tool_frame)
        if tool_offset is not None:
            tool = self.model.frames[self.tool_id]
            self.tool_id = self.model.addFrame(pin.Frame(f"{tool_frame}_believed", tool.parentJoint, self.tool_id,
                                                         tool.placement * pin.SE3(tool_offset), pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self.tip_id = self.model.getFrameId(TIP_FRAME)
        self.wMt = np.asarray(wMt, dtype=float)
        self.lower = self.model.lowerPositionLimit.copy()
        self.upper = self.model.upperPositionLimit.copy()
        self.velocity_limit = self.model.velocityLimit.copy()

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """4x4 pose of the tool frame in the world (wMc for a camera)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.wMt @ self.data.oMf[self.tool_id].homogeneous

    def frame_pose(self, frame: str, q: np.ndarray) -> np.ndarray:
        """4x4 pose of any URDF frame (a link) in the world at joints q."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.wMt @ self.data.oMf[self.model.getFrameId(frame)].homogeneous

    def jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J_tool, J_op) at q, from one Pinocchio pass.

        J_tool (6x4): tool twist [v; w] in the tool frame per joint rate (J_c for a camera).
        J_op (4x4): feasible twist W = (w_x, w_y, w_z, v_z) of the shaft-aligned tip frame per
        joint rate. Within the URDF's +-60 degree limits its smallest singular value stays above
        cos(60 deg) = 0.5.
        """
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        Jc = pin.getFrameJacobian(self.model, self.data, self.tool_id, pin.LOCAL)
        Jop = pin.getFrameJacobian(self.model, self.data, self.tip_id, pin.LOCAL)[FEASIBLE_ROWS]
        return Jc, Jop

    def trocar_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_t (4x4): (w_x, w_y, w_z) of the shaft in the fixed trocar frame and the insertion rate
        v_z, per joint rate. Rotation rates in the trocar frame do not depend on the roll, which
        suits a controller that leaves the roll free (Krupa's instrument)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J_aligned = pin.getFrameJacobian(self.model, self.data, self.tip_id, pin.LOCAL_WORLD_ALIGNED)
        J_local = pin.getFrameJacobian(self.model, self.data, self.tip_id, pin.LOCAL)
        return np.vstack([J_aligned[3:6], J_local[2:3]])

    def position_jacobian(self, q: np.ndarray) -> np.ndarray:
        """(3x4): the tool frame origin's velocity in the world (m/s) per joint rate."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        J = pin.getFrameJacobian(self.model, self.data, self.tool_id, pin.LOCAL_WORLD_ALIGNED)
        return self.wMt[:3, :3] @ J[:3]

    def twist_basis(self, q: np.ndarray) -> np.ndarray:
        """H (6x4): tool twist [v; w] (tool frame) produced by a feasible twist W, v_c = H W."""
        Jc, Jop = self.jacobians(q)
        return Jc @ np.linalg.inv(Jop)

    def joint_rates(self, q: np.ndarray, W: np.ndarray) -> np.ndarray:
        """q_dot = J_op^-1 W, damped near singularities (a guard for models with wider limits)."""
        return damped_pinv(self.jacobians(q)[1]) @ W


def fulcrum_error(wP_trocar: np.ndarray, wP_shaft: np.ndarray, w_axis: np.ndarray) -> float:
    """Distance (m) from the trocar point to the shaft axis (a point on it and its direction)."""
    r = wP_trocar - wP_shaft
    axis = w_axis / np.linalg.norm(w_axis)
    # |r x axis| = |r - (r . axis) axis|
    return float(np.linalg.norm(r - (r @ axis) * axis))
