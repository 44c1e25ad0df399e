"""A laser spot renders where K projects it; frames and commands keep their latency and delay.
(The K projection against rendered discs, with both renderers: tests/test_gl_renderer.py.)"""
import numpy as np


def test_laser_spot_in_the_scenario_renders_where_k_projects_it(make_sim):
    sim = make_sim("laparoscope_centering", "camera.noise_std=0")
    sim.laser.update()
    wMc = sim.camera_pose()
    from surgisim.vision.spots import detect_spot

    det = detect_spot(sim.render(wMc), sim.perception.params)
    assert det.status == "found"
    assert np.linalg.norm(det.spot.uv - sim.true_spot_px(wMc)) < 0.5


def test_a_laser_that_misses_the_tissue_has_no_spot_lit_or_not(make_sim):
    """Aimed away from the phantom, the beam hits nothing: no spot, lit or off, and none drawn."""
    from surgisim.world.lights import LaserPointer

    sim = make_sim("laparoscope_centering", "camera.noise_std=0")
    laser = LaserPointer(sim.scene, [0.0, 0.0, 0.5], [0.0, 0.0, 2.0], 0.001)
    assert laser.update(1.0) is None and laser.update(0.0) is None
    assert sim.scene.client.getBasePositionAndOrientation(laser.marker.body)[0][2] < -5   # posed away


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
