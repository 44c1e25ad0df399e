"""Every law through the fulcrum holder's 4-DOF twist basis, in closed form: point IBVS (pseudo-
inverse and transpose), PBVS, 2.5D and the homography law bring the holder's camera from one
joint set to the pose another joint set gives (the goal is reachable through the fulcrum), with
u = W the feasible twist and q_dot = J_op^-1 W; the null-space law runs a secondary task."""
import numpy as np
import pinocchio as pin
import pytest

from surgisim import ROOT
from surgisim.control.free_camera import camera_points, image_points, points_interaction
from surgisim.control.homography import homography_velocity
from surgisim.control.hybrid import hybrid_velocity
from surgisim.control.hybrid_task import null_space_velocity
from surgisim.control.law import servo_velocity
from surgisim.control.pbvs import pbvs_velocity
from surgisim.features.homography import homography_from_points
from surgisim.features.point import interaction_normalized
from surgisim.kinematics.rcm import FulcrumHolder
from surgisim.linalg import homogeneous, rpy_matrix

wMt = homogeneous(rpy_matrix(np.radians([180.0, 0.0, 0.0])), [0.0, 0.0, 0.16])
HOLDER = FulcrumHolder(ROOT / "robots/laparoscope_holder.urdf", "camera_0deg", wMt)
# four points on the organ below the trocar (world, m), on a plane (the homography law needs one)
wP = np.array([[-0.01, -0.01, 0.03], [0.012, -0.008, 0.03], [0.01, 0.011, 0.03], [-0.009, 0.01, 0.03]])
Q_GOAL = np.array([0.05, -0.04, 0.07, 0.1])
Q_START = np.array([0.15, -0.12, 0.06, 0.35])


def cMw(q):
    return pin.SE3(np.linalg.inv(HOLDER.tool_pose(q)))


def run(law, q, steps=400, dt=0.02):
    for _ in range(steps):
        W = law(q, HOLDER.twist_basis(q))
        q = q + dt * HOLDER.joint_rates(q, W)
    return q


def ibvs(q, H):
    cP, cdP = camera_points(cMw(q), wP), camera_points(cMw(Q_GOAL), wP)
    return servo_velocity(image_points(cP) - image_points(cdP), points_interaction(cP), 2.0, H)


def pbvs(q, H):
    return pbvs_velocity(cMw(q), cMw(Q_GOAL), 2.0, H=H)


def ibvs_transpose(q, H):
    cP, cdP = camera_points(cMw(q), wP), camera_points(cMw(Q_GOAL), wP)
    return servo_velocity(image_points(cP) - image_points(cdP), points_interaction(cP), 1.0, H, inverse="transpose")


def homography(q, H):
    m = image_points(camera_points(cMw(q), wP)).reshape(-1, 2)
    m_star = image_points(camera_points(cMw(Q_GOAL), wP)).reshape(-1, 2)
    return homography_velocity(homography_from_points(m_star, m), np.array([0.0, 0.0, 1.0]), 0.1, 1.0, H=H)


def two_and_half_d(q, H):
    cMc, cdMc = cMw(q), cMw(Q_GOAL)
    p, p_star = cMc.act(wP[0]), cdMc.act(wP[0])
    cdRc = (cdMc * cMc.inverse()).rotation
    return hybrid_velocity(p[:2] / p[2], p_star[:2] / p_star[2], p[2] / p_star[2], cdRc, p_star[2], 2.0, H=H)


@pytest.mark.parametrize("law, steps", [(ibvs, 400), (pbvs, 400), (two_and_half_d, 400), (ibvs_transpose, 3000),
                                         (homography, 1500)],
                         ids=["ibvs", "pbvs", "2.5d", "ibvs-transpose", "homography"])
def test_law_through_the_holder_reaches_the_goal_joints(law, steps):
    q = run(law, Q_START.copy(), steps)
    assert np.abs(q - Q_GOAL).max() < 1e-4, q - Q_GOAL


def test_null_space_law_rolls_the_scope_without_moving_the_centred_point():
    """Berry's hybrid law through the holder: the primary task centres one point (2 rows, 4
    inputs); the secondary asks for a roll rate; its projection rolls the scope while the point
    stays centred."""
    target = wP[0]
    roll_rate = np.array([0.0, 0.0, 0.3, 0.0])     # feasible twist W = (w_x, w_y, w_z, v_z): roll about the axis

    def centre(q):
        p = cMw(q).act(target)
        return p[:2] / p[2], p

    q = Q_START.copy()
    errors = []
    for _ in range(600):
        (x, y), p = centre(q)
        H = HOLDER.twist_basis(q)
        L = interaction_normalized(x, y, p[2])
        W = null_space_velocity(np.array([x, y]), L, np.zeros(4), -roll_rate, 2.0, 1.0, H=H)
        q = q + 0.01 * HOLDER.joint_rates(q, W)
        errors.append(np.hypot(x, y))
    assert errors[-1] < 1e-4                               # centred ...
    assert abs(q[3] - Q_START[3]) > 0.5                    # ... while the roll travelled (0.3 rad/s x 6 s)


def test_the_pseudo_inverse_drops_a_direction_below_vpservos_cut_off():
    """A task Jacobian with one singular value 1e-9 of the other: numpy's default pseudo-inverse
    turns a unit error along it into a 1e9 command; with vpServo's 1e-6 cut-off (the laws'
    default) that direction gets none and the other is served as before."""
    from surgisim.control.law import servo_velocity

    J = np.diag([1.0, 1e-9])
    e = np.array([0.5, 1.0])
    assert np.allclose(servo_velocity(e, J, 1.0, rcond=None), [-0.5, -1e9])
    assert np.allclose(servo_velocity(e, J, 1.0), [-0.5, 0.0], atol=1e-12)
