"""The holder's two models (Pinocchio, PyBullet) agree, and the fulcrum holds by construction."""
import numpy as np
import pytest

from conftest import rotation_angle
from surgisim import ROOT
from surgisim.kinematics.joints import integrate, saturate
from surgisim.kinematics.rcm import FulcrumHolder, fulcrum_error
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.world.scene import Scene

URDF = ROOT / "robots" / "laparoscope_holder.urdf"
wMt = homogeneous(rpy_matrix([np.pi, 0.1, 0.2]), [0.01, -0.02, 0.16])
TROCAR_POSES = [wMt, homogeneous(rpy_matrix(np.radians([180.0, 30.0, 0.0])), [0.0, 0.0, 0.16]),
                homogeneous(np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]), [0.0, 0.0, 0.16])]


@pytest.mark.parametrize("trocar", range(len(TROCAR_POSES)))
@pytest.mark.parametrize("camera", ["camera_0deg", "camera_30deg"])
def test_pinocchio_and_pybullet_give_the_same_camera_pose(camera, trocar):
    """Random joints within limits, trocar poses including exact 180 degree rotations."""
    holder = FulcrumHolder(URDF, camera, TROCAR_POSES[trocar])
    scene = Scene()
    body, links = scene.load_robot(URDF, TROCAR_POSES[trocar])
    rng = np.random.default_rng(1)
    worst_p = worst_r = 0.0
    for _ in range(200):
        q = rng.uniform(holder.lower, holder.upper)
        scene.set_joints(body, q)
        p, R = scene.link_frame(body, links[camera])
        wMc = holder.tool_pose(q)
        worst_p = max(worst_p, np.linalg.norm(p - wMc[:3, 3]))
        worst_r = max(worst_r, rotation_angle(R.T @ wMc[:3, :3]))
    scene.close()
    assert worst_p < 1e-9 and worst_r < 1e-9, (worst_p, worst_r)


def test_oblique_camera_looks_30_degrees_off_the_shaft():
    holder0 = FulcrumHolder(URDF, "camera_0deg", wMt)
    holder30 = FulcrumHolder(URDF, "camera_30deg", wMt)
    q = np.array([0.2, -0.1, 0.08, 0.4])
    z0, z30 = holder0.tool_pose(q)[:3, 2], holder30.tool_pose(q)[:3, 2]
    assert np.degrees(np.arccos(z0 @ z30)) == pytest.approx(30.0, abs=1e-9)


def test_feasible_twist_obeys_the_trocar_constraint():
    """v_c = H W for a forward-viewing scope: v_x = d w_y, v_y = -d w_x, v_z = insertion rate."""
    holder = FulcrumHolder(URDF, "camera_0deg", wMt)
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(holder.lower, holder.upper)
        q[1] = rng.uniform(-0.8, 0.8)
        W = rng.normal(size=4)
        d = q[2]
        expected = np.array([d * W[1], -d * W[0], W[3], W[0], W[1], W[2]])
        np.testing.assert_allclose(holder.twist_basis(q) @ W, expected, atol=1e-12)
        # and the joint rates realise that twist through the full Jacobian
        qdot = holder.joint_rates(q, W)
        np.testing.assert_allclose(holder.jacobians(q)[0] @ qdot, expected, atol=1e-9)


def test_shaft_stays_on_the_trocar_under_random_motion():
    holder = FulcrumHolder(URDF, "camera_0deg", wMt)
    scene = Scene()
    body, links = scene.load_robot(URDF, wMt)
    rng = np.random.default_rng(3)
    q = np.array([0.0, 0.0, 0.07, 0.0])
    worst = 0.0
    for _ in range(500):
        q, _ = integrate(q, saturate(rng.normal(0, 2, 4), holder.velocity_limit), 0.01, holder.lower, holder.upper)
        scene.set_joints(body, q)
        p, R = scene.link_frame(body, links["shaft"])
        worst = max(worst, fulcrum_error(wMt[:3, 3], p, R[:, 2]))
        assert np.all(q >= holder.lower) and np.all(q <= holder.upper)
    scene.close()
    assert worst < 1e-9


def test_integration_stops_at_joint_limits_and_saturation_keeps_direction():
    lower, upper = np.array([-1.0, 0.0]), np.array([1.0, 0.2])
    q, applied = integrate(np.array([0.99, 0.1]), np.array([5.0, 1.0]), 0.01, lower, upper)
    np.testing.assert_allclose(q, [1.0, 0.11])
    np.testing.assert_allclose(applied, [1.0, 1.0])
    qdot = saturate(np.array([4.0, -1.0]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(qdot, [1.0, -0.25])
