"""The laparoscope centres the rendered laser spot: scenario criteria and control-law physics."""
import json

import numpy as np
import pytest

from surgisim.cli import main
from conftest import true_error
from surgisim.vision.spots import detect_spot


def test_scenario_meets_its_criteria(tmp_path, capsys):
    metrics_path = tmp_path / "m.json"
    code = main(["run", "laparoscope_centering", "--no-record", "--metrics", str(metrics_path)])
    m = json.loads(metrics_path.read_text())
    assert code == 0, capsys.readouterr()
    assert m["initial_error_px"] >= 80
    assert m["final_error_px"] < 0.5
    assert m["settling_time_s"] < 3
    assert m["max_overshoot_ratio"] < 0.1
    assert m["features_lost_frames"] == 0
    assert m["detection_error_max_px"] < 0.5  # the distractor was never taken for the spot
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0
    for key in ("frames", "sim_time_s", "wall_time_s", "realtime_factor"):
        assert m[key] > 0


def kinematic_sim(make_sim, *overrides):
    """No latency, no compute delay, no noise, camera and control at 100 Hz, the calibration the
    truth (the overrides may set errors)."""
    return make_sim("laparoscope_centering", "camera.noise_std=0", "camera.latency_s=0", "controller.compute_delay_s=0",
                    "camera.rate_hz=100", "controller.rate_hz=100", "calibration.scale=0", *overrides)


def true_depth(make_sim) -> float:
    """Depth of the spot in the camera frame at the start (ground truth, for the test only)."""
    probe = make_sim("laparoscope_centering")
    probe.laser.update()
    return float((np.linalg.inv(probe.camera_pose()) @ np.append(probe.laser.spot.point, 1.0))[2])


def decay_rate(sim, lo_px, hi_px) -> float:
    t, err = np.array(sim.history.frame_t), true_error(sim)
    window = (err < hi_px) & (err > lo_px)
    assert window.sum() > 20
    return -np.polyfit(t[window], np.log(err[window]), 1)[0]


def test_the_specular_distractor_is_in_view_and_rejected(make_sim):
    """The scenario's streak passes the threshold (a plain threshold would pick it) but not the
    shape test, at the start and at the goal."""
    sim = make_sim("laparoscope_centering")
    for duration in (0.0, 3.0):
        if duration:
            sim.run(duration)
        sim.laser.update()
        det = detect_spot(sim.render(sim.camera_pose()), sim.perception.params)
        assert det.status == "found"
        assert any(b.elongation > 3 * sim.perception.params.max_elongation and b.area >= sim.perception.params.min_area_px
                   for b in det.rejected)


def test_kinematic_setting_decays_exponentially_at_lambda(make_sim):
    """Exact depth: |e(t)| = |e0| exp(-lambda t)."""
    gain = 2.0
    sim = kinematic_sim(make_sim, f"controller.gain={gain}", f"controller.depth_m={true_depth(make_sim)}")
    sim.run(2.5)
    rate = decay_rate(sim, 2.0, 0.6 * true_error(sim)[0])
    assert abs(rate - gain) / gain < 0.10, rate


@pytest.mark.parametrize("depth_factor", [0.5, 2.0])
def test_wrong_depth_scales_the_rate_as_the_model_predicts(make_sim, depth_factor):
    """Near the image centre J_w ~ fx (1 + d/Z) for insertion depth d (seed 003 fulcrum
    kinematics), so a depth estimate Z_hat turns lambda into lambda (1 + d/Z) / (1 + d/Z_hat)."""
    gain, Z = 2.0, true_depth(make_sim)
    Z_hat = depth_factor * Z
    sim = kinematic_sim(make_sim, f"controller.gain={gain}", f"controller.depth_m={Z_hat}")
    sim.run(3.0)
    d = sim.scenario.robot.q0[2]
    predicted = gain * (1 + d / Z) / (1 + d / Z_hat)
    rate = decay_rate(sim, 1.0, 15.0)
    assert abs(rate - predicted) / predicted < 0.10, (rate, predicted)


@pytest.mark.parametrize("overrides", [
    ("controller.dof=4",),
    ("controller.interaction='desired'",),
    ("controller.interaction='mean'", "controller.depth_m=0.1"),     # depth over-estimated 2x
    ("controller.depth_m=0.025",),                                   # under-estimated 2x
    ("robot.camera_frame='camera_30deg'", "robot.q0=[-0.3, 0.1, 0.07, 0.3]"),  # 30 degree oblique scope
    ("controller.desired_px=[100, 80]",),                           # any desired pixel
])
def test_variants_converge(make_sim, overrides):
    sim = make_sim("laparoscope_centering", *overrides)
    m = sim.run(5.0)
    assert m["final_error_px"] < 0.5, m


def test_lost_spot_holds_still_then_resumes(make_sim):
    sim = make_sim("laparoscope_centering")
    sim.run(0.5)
    aim = sim.laser.direction * 0.1 + sim.laser.origin
    sim.laser.aim_at([0.18, 0.12, 0.0])  # spot lands far outside the field of view
    sim.run(0.1)  # let the last good frame through the latency and the compute delay
    q_held = sim.plant.q.copy()
    lost_before = sim.metrics(1.0)["features_lost_frames"]
    sim.run(1.0)
    np.testing.assert_array_equal(sim.plant.q, q_held)
    m = sim.metrics(1.0)
    assert m["features_lost_frames"] - lost_before >= 49
    sim.laser.aim_at(aim)
    m = sim.run(3.0)
    assert m["final_error_px"] < 0.5
    assert np.all(np.isfinite(np.array(sim.history.q)))


def test_runs_are_deterministic_and_simulations_independent(make_sim):
    a, b = make_sim("laparoscope_centering", "run.seed=7"), make_sim("laparoscope_centering", "run.seed=7")
    for _ in range(400):  # interleaved in one process, each with its own BulletClient
        a.step()
        b.step()
    np.testing.assert_array_equal(np.array(a.history.q), np.array(b.history.q))
    np.testing.assert_array_equal(np.array(a.measured_px), np.array(b.measured_px))
    c = make_sim("laparoscope_centering", "run.seed=8")
    c.run(0.8)
    assert not np.array_equal(np.array(c.measured_px), np.array(a.measured_px))
