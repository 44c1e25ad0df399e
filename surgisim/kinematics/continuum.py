"""Flexible endoscope: a constant-curvature bending section and the rigid chain that models it.

The endoscope (robots/flexible_endoscope.urdf, written by robots/make_flexible_endoscope.py) is
base -> insertion (prismatic along base z) -> roll (about z) -> shaft -> bending section -> tip,
with the camera at the tip (OpenCV axes: z forward along the tip tangent, x right, y down).

Bending section of length L, bent by theta = kappa L in the plane at angle phi from the shaft's
x axis (Webster & Jones 2010, "Design and kinematic modeling of constant curvature continuum
robots: a review", IJRR 29(13)): the tip pose relative to the section's base is
    R = Rz(phi) Ry(theta) Rz(-phi),
    p = L (cos phi (1 - cos theta) / theta, sin phi (1 - cos theta) / theta, sin theta / theta).
phi is undefined at theta = 0, so the section is commanded in u = (bend_x, bend_y) =
(theta cos phi, theta sin phi), rad: the tip's rotation vector is (-bend_y, bend_x, 0), smooth
through the straight pose. The section's frame rolls with the shaft, so at any roll bend_x > 0
turns the camera towards its +x (right) and bend_y > 0 towards its +y (down).

Rigid chain: Rz(phi), then N + 1 revolute joints about y turning theta t_0, ..., theta t_N
(sum t_k = 1) separated by N straight links of lengths L w_1 .. L w_N, then Rz(-phi). The tip
orientation is exact for any fractions. The tip position is L sum_k w_k e^(i theta tau_k) in the
bending plane (tau_k = t_0 + ... + t_(k-1), the link's direction), a quadrature of
L int_0^1 e^(i theta s) ds, the exact arc: with tau, w the N-point Gauss-Legendre nodes and weights
on [0, 1] it is exact for polynomials of degree 2N - 1, and the tip error is at most
sqrt(2) L theta^(2N) (N!)^4 / ((2N + 1) ((2N)!)^3)  (chain_tip_error_bound; plus rounding). No chain whose joint
values are linear in the two masters (what Pinocchio's mimic joints allow) can be exact: its tip
is a trigonometric polynomial in theta, the arc has a 1/theta. The chord-length chain
Rz(phi) [Ry(theta/N) Tz(c(theta))]^N Rz(-phi) is exact but its prismatic c is not linear in theta;
N equal segments L/N, each bent by theta/N at its midpoint (the trapezoidal rule), err by about
L theta 2 sin(theta/2) / (12 N^2): 0.15 mm at N = 10, L = 50 mm, theta = 120 degrees, where the
Gauss chain's bound is 1e-25 m (measured: 6e-17 m, rounding). Each Gauss link points along the
arc's tangent at a point of the arc piece it stands for (the nodes interlace with the cumulative
weights): the rendered chain's joints stay within 0.1 mm of the arc there.

Pinocchio (pin >= 3.5, URDF loaded with mimic=True) keeps the chain at 4 DOF,
q = (insertion, roll, phi, t_0 theta): every other bending joint mimics phi (the closing Rz(-phi),
multiplier -1) or the first y joint (multiplier t_k / t_0). PyBullet ignores mimic tags: the
simulation sets every joint from joint_values().

Frames: b the URDF root "base" (placed in the world by wMb), c the tool frame (default "camera").
Controls x = (insertion m, roll rad, bend_x rad, bend_y rad). Twists [v; w] in the tool frame
(Pinocchio's LOCAL); metres, radians, seconds.
"""
from math import factorial
from pathlib import Path

import numpy as np
import pinocchio as pin

from surgisim.quiet import quiet_c_output

#: The Pinocchio model's four DOF, in order: insertion, roll, bending plane phi, first y joint.
JOINTS = ("insertion", "roll", "bend_plane", "bend_0")
CAMERA_FRAME = "camera"
_PHI, _THETA = 2, 3  # indices of the bending masters in q


def section_geometry(segments: int) -> tuple[np.ndarray, np.ndarray]:
    """(turns, links) of the N-segment chain: turns (N + 1,) the fraction of theta each y joint
    bend_0 .. bend_N turns, links (N,) the fraction of L each link between them spans; both sum to
    1 (N-point Gauss-Legendre rule on [0, 1]: link k points along the arc tangent at node k)."""
    if segments < 1:
        raise ValueError(f"segments must be >= 1, got {segments}")
    nodes, weights = np.polynomial.legendre.leggauss(segments)
    tau = (nodes + 1.0) / 2.0
    return np.diff(np.concatenate([[0.0], tau, [1.0]])), weights / 2.0


def chain_tip_error_bound(theta: float, length: float, segments: int) -> float:
    """Upper bound (m) on |chain tip - arc tip| for bending theta (rad): the Gauss-Legendre error
    |f^(2N)| (N!)^4 / ((2N + 1) ((2N)!)^3) on each in-plane coordinate of L e^(i theta s)."""
    n = segments
    c = factorial(n) ** 4 / ((2 * n + 1) * factorial(2 * n) ** 3)
    return float(np.sqrt(2.0) * length * c * abs(theta) ** (2 * n))


def polar(bend) -> tuple[float, float]:
    """(theta, phi) of bend = (theta cos phi, theta sin phi); phi = 0 for the straight section
    (also for (-0.0, 0.0), where arctan2 gives pi)."""
    bx, by = map(float, bend)
    theta = float(np.hypot(bx, by))
    return theta, float(np.arctan2(by, bx)) if theta > 0.0 else 0.0


def within_stop(bend, theta_max: float) -> np.ndarray:
    """The bending (bend_x, bend_y), rad, held at the section's stop: theta = |bend| at most
    theta_max, the bending plane phi kept."""
    bend = np.asarray(bend, dtype=float)
    theta = float(np.hypot(*bend))
    return bend * (theta_max / theta) if theta > theta_max else bend


def arc_pose(theta: float, phi: float, length: float) -> np.ndarray:
    """4x4 pose of the exact constant-curvature tip in the section's base frame (Webster & Jones:
    R = Rz(phi) Ry(theta) Rz(-phi), p as in the module docstring); theta in rad, length in m."""
    # (1 - cos t) / t = sin(t/2) sinc(t/2) and sin t / t = sinc t: both finite at theta = 0
    lateral = length * np.sin(theta / 2) * np.sinc(theta / (2 * np.pi))
    M = np.eye(4)
    M[:3, :3] = pin.exp3(theta * np.array([-np.sin(phi), np.cos(phi), 0.0]))
    M[:3, 3] = lateral * np.cos(phi), lateral * np.sin(phi), length * np.sinc(theta / np.pi)
    return M


class FlexibleEndoscope:
    """Kinematics of the 4-DOF endoscope (insertion, roll, bend_x, bend_y): tool pose, LOCAL
    Jacobian, and every URDF joint's value for PyBullet."""

    def __init__(self, urdf: Path, wMb: np.ndarray = np.eye(4), tool_frame: str = CAMERA_FRAME):
        with quiet_c_output():
            self.model = pin.buildModelFromUrdf(str(urdf), mimic=True)
        self.data = self.model.createData()
        masters = tuple(self.model.names[i] for i in range(1, self.model.njoints)
                        if self.model.joints[i].nv == 1)
        if masters != JOINTS:
            raise ValueError(f"{urdf}: expected the DOF {JOINTS} (loaded with mimic joints), found {masters}")
        if not self.model.existFrame(tool_frame):
            raise ValueError(f"{urdf}: no frame {tool_frame!r}")
        self.tool_id = self.model.getFrameId(tool_frame)
        self.wMb = np.array(wMb, dtype=float)
        #: every moving URDF joint in URDF (= PyBullet) order, and its value per q: value = A q
        self.joint_names = tuple(self.model.names[1:])
        self._A = np.zeros((len(self.joint_names), self.model.nq))
        for row, joint in enumerate(self.model.joints[1:]):
            mimic = joint.extract()
            scaling = getattr(mimic, "scaling", 1.0)
            if getattr(mimic, "offset", 0.0) != 0.0:
                raise ValueError(f"{urdf}: joint {self.joint_names[row]} has a mimic offset")
            self._A[row, joint.idx_q] = scaling
        #: theta / q[3] = 1 + sum of the multipliers t_k / t_0 of the y joints mimicking bend_0
        self.theta_per_q = float(self._A[:, _THETA].sum())
        self.segments = int(np.count_nonzero(self._A[:, _THETA])) - 1
        #: bending-section length L (m): the links between the first and the last y joint
        first, last = (self.model.getJointId(f"bend_{k}") for k in (0, self.segments))
        self.length = float(sum(self.model.jointPlacements[j].translation[2] for j in range(first + 1, last + 1)))
        #: the URDF's limits of q (insertion m, roll rad, phi rad, t_0 theta rad)
        self.lower, self.upper = self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()
        #: the largest bending theta (rad): the first y joint's upper limit over its share t_0
        self.theta_max = float(self.upper[_THETA] * self.theta_per_q)

    def configuration(self, x) -> np.ndarray:
        """Pinocchio q (insertion, roll, phi, t_0 theta) for controls x."""
        theta, phi = polar(x[2:4])
        return np.array([x[0], x[1], phi, theta / self.theta_per_q])

    def joint_values(self, x) -> np.ndarray:
        """Every moving joint's value (rad or m), in URDF order (self.joint_names): PyBullet's
        joints 0 .. len - 1, which ignore the URDF's mimic tags."""
        return self._A @ self.configuration(x)

    def tool_pose(self, x) -> np.ndarray:
        """4x4 pose of the tool frame in the world (wMc for the camera)."""
        pin.framesForwardKinematics(self.model, self.data, self.configuration(x))
        return self.wMb @ self.data.oMf[self.tool_id].homogeneous

    def _local_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Tool Jacobian (6x4, LOCAL) per Pinocchio rate q_dot."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, self.tool_id, pin.LOCAL)

    def jacobian(self, x) -> np.ndarray:
        """J (6x4): tool twist [v; w] in the tool frame per (insertion, roll, bend_x, bend_y) rate.

        Chain rule through the polar chart: d/dtheta along (cos phi, sin phi) and (d/dphi) / theta
        across it. At theta = 0 the across-derivative is the along-derivative of the plane turned
        by 90 degrees, so the columns are d/dtheta at phi = 0 and at phi = pi / 2.
        """
        q = self.configuration(x)
        theta, phi = polar(x[2:4])
        Jq = self._local_jacobian(q)
        along = Jq[:, _THETA] / self.theta_per_q
        if theta == 0.0:  # phi = 0: along is d/d bend_x, and d/d bend_y is along in the plane phi = pi / 2
            q[_PHI] = np.pi / 2
            return np.column_stack([Jq[:, :2], along, self._local_jacobian(q)[:, _THETA] / self.theta_per_q])
        across = Jq[:, _PHI] / theta
        c, s = np.cos(phi), np.sin(phi)
        return np.column_stack([Jq[:, :2], c * along - s * across, s * along + c * across])
