"""A 3D point projected with K lands on the rendered blob's centroid."""
import cv2
import numpy as np

from surgisim.camera.model import Intrinsics, column_major, gl_projection, gl_view
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.vision.spots import bright_blobs
from surgisim.world.scene import Lighting, Scene


def test_k_projection_matches_rendered_disc_centroid():
    """Discs facing the camera anywhere in the image, off-centre principal point, oblique pose."""
    intr = Intrinsics(fx=300.0, fy=290.0, cx=150.3, cy=126.8, width=320, height=240)
    scene = Scene()
    disc = scene.add_marker("disc", (0.0008,), (1, 1, 1, 1))
    wMc = homogeneous(rpy_matrix([0.4, -0.3, 1.1]), [0.02, -0.01, 0.3])
    backdrop = scene.add_marker("box", (1.0, 1.0, 0.001), (0.1, 0.1, 0.1, 1))
    scene.set_pose(backdrop, wMc @ homogeneous(np.eye(3), [0, 0, 0.4]))
    view, proj = column_major(gl_view(wMc)), column_major(gl_projection(intr, 0.005, 1.0))
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(25):
        Z = rng.uniform(0.04, 0.15)
        cP = np.array([rng.uniform(-0.4, 0.4) * Z, rng.uniform(-0.3, 0.3) * Z, Z])
        scene.set_pose(disc, wMc @ homogeneous(rpy_matrix([np.pi, 0, 0]), cP))  # disc normal toward the camera
        img = scene.render(view, proj, intr.width, intr.height, -wMc[:3, 2], Lighting())
        (blob,) = bright_blobs(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), 128)
        worst = max(worst, np.linalg.norm(blob.uv - intr.project(cP)))
    scene.close()
    assert worst < 0.5, worst


def test_laser_spot_in_the_scenario_renders_where_k_projects_it(make_sim):
    sim = make_sim("laparoscope_centering", "camera.noise_std=0")
    sim.laser.update()
    wMc = sim.camera_pose()
    from surgisim.vision.spots import detect_spot

    det = detect_spot(sim.render(wMc), sim.perception.params)
    assert det.status == "found"
    assert np.linalg.norm(det.spot.uv - sim.true_spot_px(wMc)) < 0.5


def test_frames_reach_vision_after_the_latency(make_sim):
    sim = make_sim("laparoscope_centering", "camera.latency_s=0.04", "camera.rate_hz=50")
    arrivals = []
    for _ in range(60):  # 0.12 s at dt = 2 ms
        before = len(sim.history.frame_t)
        sim.step()
        if len(sim.history.frame_t) > before:
            arrivals.append((sim.history.frame_t[-1], sim.t - sim.dt))
    assert [round(a - e, 9) for e, a in arrivals] == [0.04] * len(arrivals)
    assert [round(e, 9) for e, _ in arrivals] == [0.0, 0.02, 0.04, 0.06]


def test_a_command_acts_after_the_compute_delay(make_sim):
    """First frame delivered at the latency (20 ms); the robot starts moving compute_delay later."""
    for delay in (0.0, 0.01, 0.03):
        sim = make_sim("laparoscope_centering", f"controller.compute_delay_s={delay}")
        q0 = sim.plant.q.copy()
        while np.array_equal(sim.plant.q, q0):
            sim.step()
        assert round((sim.n - 1) * sim.dt, 9) == round(0.02 + delay, 9)
