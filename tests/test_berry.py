"""Berry's navigation around an unknown object (seed 002, Sec. 3.2): the hybrid law in closed form,
the object's exact image against dense sampling, and the rendered scenario measured from ground
truth: centred within 5 px and sized within 5 % while the camera sweeps 40 degrees around it."""
import math
import re

import numpy as np
import pytest

from surgisim.control.hybrid_task import null_space_velocity, null_space_projector
from surgisim.errors import ScenarioError
from surgisim.scenario import load
from surgisim.tasks.berry import Berry, Ellipsoid, equilibrium_interaction, twist_basis
from surgisim.viz.berry import BerryRecorder
from conftest import entity_rows, load_error


def run(*overrides, recorder=None) -> tuple[Berry, dict]:
    task = Berry(load("berry_navigation", overrides), recorder=recorder)
    try:
        return task, task.run()
    finally:
        task.close()


@pytest.fixture(scope="module")
def navigation():
    return run()


def test_object_stays_centred_and_sized_while_the_camera_travels_around_it(navigation):
    task, m = navigation
    # measured on the 2-core machine, the default calibration errors: 1.71 px, 1.8 % (the mask's
    # pixel-centre bias: L reads 1 px short, so the true size settles 1 px above L*), 40.3 deg, 0.7 %
    assert m["centre_error_max_px"] < 2.1 and m["centre_error_final_px"] < 1.5
    assert m["size_error_max_ratio"] < 0.03
    assert m["travel_angle_deg"] > 32.0
    assert m["distance_variation_ratio"] < 0.02
    assert m["features_lost_frames"] == 0 and m["frames"] == 249
    # the positioning phase took it from 74 px off-centre and 14 % small to the goal: the
    # principal point the law believes (calibration.py), in true pixels
    s, t, K, Kb = np.array(task.true_s), np.array(task.history.frame_t), task.intrinsics, task.believed_intrinsics
    centre_px = np.hypot(K.fx * s[:, 0] + K.cx - Kb.cx, K.fy * s[:, 1] + K.cy - Kb.cy)
    assert centre_px[0] > 50 and s[0, 2] / task.L_star < 0.9
    assert centre_px[(t > 2.5) & (t < 3.0)].max() < 0.5
    # vision agrees with the truth in pixels (its features are normalised with the believed
    # intrinsics, the truth's with the true ones): centre within the pixel grid, L_L short by the
    # pixel-centre bias
    pixels = lambda f, K: np.column_stack([K.fx * f[:, 0] + K.cx, K.fy * f[:, 1] + K.cy, K.fy * f[:, 2]])
    err = pixels(np.array(task.measured_s), Kb) - pixels(s, K)
    assert np.abs(err[:, :2]).max() < 0.7 and -2.6 < err[:, 2].min() and err[:, 2].max() < 0.5


def test_travel_lag_is_the_depth_estimate_error_in_closed_form():
    """Steady travel needs v_x = V and x_dot = -V / z - z* w_y / z* = 0, while the feed-forward's
    orbit has radius z*: the hybrid law settles at e_x = V (1/z* - 1/z) / lambda (any gamma). The
    formula has no calibration error: the camera's calibration is the truth here."""
    task, _ = run("controller.z_estimate_m=0.05", "run.duration_s=6.0", "calibration.scale=0")
    ctl, V = task.scenario.controller, task.scenario.navigation.velocity_mps[0]
    t, s = np.array(task.history.frame_t), np.array(task.true_s)
    late = t > 4.5
    z = np.mean([np.linalg.norm(M[:3, 3] - task.object.centre) for M, on in zip(task.history.wMc, late) if on])
    predicted_px = task.intrinsics.fx * V * (1 / ctl.z_estimate_m - 1 / z) / ctl.gain
    measured_px = task.intrinsics.fx * s[late, 0].mean()
    assert predicted_px < -2.8   # 3.6 px behind, the object lagging against the travel
    assert measured_px == pytest.approx(predicted_px, rel=0.1)


def test_delta_along_the_motion_couples_the_distance():
    """Berry: T_z decouples only when Delta is orthogonal to the motion; along it, the object's
    changing extent drives v_z and the camera-object distance drifts (measured 7.4 % vs 0.7 %)."""
    _, m = run('navigation.axis="parallel"')
    assert m["distance_variation_ratio"] > 0.05


def test_secondary_motion_leaves_the_primary_task_unchanged():
    rng = np.random.default_rng(1)
    for H in (None, rng.standard_normal((6, 5))):
        L = rng.standard_normal((3, 6))
        W = L if H is None else L @ H
        n = W.shape[1]
        g, g_dot = rng.standard_normal(n), rng.standard_normal(n)
        u = null_space_velocity(np.zeros(3), L, g, g_dot, gain=2.0, gamma=1.5, H=H)
        assert np.abs(W @ u).max() < 1e-12 * np.abs(u).max()
        # the primary part alone decays e1 exponentially: e1_dot = W u = -lambda e1
        e1 = rng.standard_normal(3)
        u1 = null_space_velocity(e1, L, np.zeros(n), np.zeros(n), gain=2.0, gamma=1.5, H=H)
        np.testing.assert_allclose(W @ u1, -2.0 * e1, atol=1e-12)
        P = null_space_projector(W)
        np.testing.assert_allclose(P @ P, P, atol=1e-12)


def test_navigation_feed_forward_is_the_orbit_of_radius_z_star():
    """Ker(M_R) in Berry's 5 DOF: (1, 0, 0, 0, -1/z*) and (0, 1, 0, 1/z*, 0). On the inputs
    (v, z* w), gamma = 2 gives v = V, w_y = -V_x / z*, w_x = V_y / z*: the camera circles the
    point at depth z* (Berry prints R_y = -A sin(theta) / z, a slip for cos)."""
    z, L, V = 0.065, 0.26, np.array([-0.007, 0.003])
    H = twist_basis(z)
    g_dot = np.r_[-V, 0.0, 0.0, 0.0]
    u = null_space_velocity(np.zeros(3), equilibrium_interaction(L, z), np.zeros(5), g_dot, gain=3.0, gamma=2.0, H=H)
    np.testing.assert_allclose(H @ u, [V[0], V[1], 0.0, V[1] / z, -V[0] / z, 0.0], atol=1e-15)


def test_object_image_is_exact():
    """The conic's extents against densely sampled surface points, and the rendered mesh
    (vertices on the surface) within its faceting, 1 - cos(pi / 64) = 0.12 %."""
    obj = Ellipsoid(np.array([0.01, -0.005, 0.05]), np.array([0.012, 0.009, 0.007]))
    rng = np.random.default_rng(3)
    for _ in range(5):
        eye = obj.centre + rng.uniform(0.05, 0.09) * np.r_[rng.uniform(-0.6, 0.6, 2), 1.0]
        z = (obj.centre + rng.uniform(-0.01, 0.01, 3) - eye)
        z /= np.linalg.norm(z)
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        wMc = np.eye(4)
        wMc[:3, :3], wMc[:3, 3] = np.column_stack([x, np.cross(z, x), z]), eye
        cMw, beta = np.linalg.inv(wMc), rng.uniform(0, np.pi)
        th, ph = np.meshgrid(np.linspace(0, np.pi, 301), np.linspace(0, 2 * np.pi, 600), indexing="ij")
        dense = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1).reshape(-1, 3)
        vertices = obj.mesh()[0]
        for points, rel in ((dense * obj.semi_axes, 5e-5), (vertices, 2e-3)):
            cP = (points + obj.centre) @ cMw[:3, :3].T + cMw[:3, 3]
            xy = cP[:, :2] / cP[:, 2:]
            for angle, (lo, hi) in zip((0.0, np.pi / 2, beta), obj.image_extents(cMw, (0.0, np.pi / 2, beta))):
                t = xy @ [math.cos(angle), math.sin(angle)]
                assert abs(t.min() - lo) < rel * (hi - lo) and abs(t.max() - hi) < rel * (hi - lo)
                assert t.min() >= lo - 1e-12 and t.max() <= hi + 1e-12


def test_a_lost_object_holds_the_camera_still():
    task, m = run("vision.hsv_low=[50, 100, 40]", "vision.hsv_high=[70, 255, 255]", "run.duration_s=0.4")
    assert m["features_lost_frames"] == m["frames"] == 9
    np.testing.assert_allclose(task.plant.wMc, task.history.wMc[0], atol=1e-15)


def test_recording_holds_the_image_overlays_and_plots(tmp_path):
    path = tmp_path / "berry.rrd"
    recorder = BerryRecorder(path, image_hz=25.0)
    run("run.duration_s=1.0", recorder=recorder)
    recorder.close()
    rows = entity_rows(path)
    for entity in ("/world/organ", "/world/object", "/world/camera", "/world/camera_path", "/world/camera/image",
                   "/world/camera/image/box", "/world/camera/image/segment", "/world/camera/image/true_box",
                   "/world/camera/image/delta", "/plots/centre_error/true", "/plots/size_error/measured",
                   "/plots/twist"):
        assert rows[entity] > 0, entity


@pytest.mark.parametrize("override, message", [
    ("navigation.velocity_mps=[0.0, 0.0]", r"navigation.velocity_mps: expected a non-zero \[Vx, Vy\]"),
    ("camera.latency_s=0.03", "camera.latency_s: expected a whole number of camera periods"),
    ("vision.hsv_low=[140, 100, 40]", r"vision.hsv_high: expected \[H <= 179, S, V\] each >= vision.hsv_low"),
])
def test_bad_keys_are_one_line_errors(override, message):
    assert re.search(message, load_error("berry_navigation", override))


def test_an_object_off_the_organ_is_a_one_line_error():
    with pytest.raises(ScenarioError, match=r"object.position_m: expected a point above the organ, got \[0.3, 0\]"):
        Berry(load("berry_navigation", ("object.position_m=[0.3, 0.0]",)))
