"""Breathing: the laparoscope keeps a mark on the breathing liver centred; the harmonic
predictor's reference correction against feedback alone (issue: physiological motion)."""
import numpy as np
import pytest

from conftest import load_error
from surgisim.errors import ScenarioError


@pytest.fixture(scope="module")
def runs():
    from surgisim.scenario import load
    from surgisim.tasks import make_simulation

    out = {}
    for mode in ("predictive", "feedback"):
        sim = make_simulation(load("breathing_laparoscope", (f"controller.mode='{mode}'",)))
        out[mode] = (sim.run(), sim)
        sim.close()
    return out


def test_prediction_keeps_the_residual_within_a_fifth_of_the_breathing_after_three_periods(runs):
    metrics, sim = runs["predictive"]
    assert metrics["rms_disturbance_mm"] > 3.0           # the liver really breathes (12 mm peak to peak)
    assert metrics["residual_ratio"] <= 0.2 and metrics["residual_ratio_mm"] <= 0.2
    assert metrics["freq_error_ratio"] < 0.05            # locked on the breathing rate
    assert metrics["features_lost_frames"] == 0
    assert metrics["joint_limit_violations"] == 0 and metrics["velocity_limit_violations"] == 0


def test_the_lead_is_identified_from_the_excitation_not_believed(runs):
    """Seed 0 believes the 80 ms compute delay 120 ms and the 20 ms drives 18 ms (calibration.py);
    0.8 s of random binary rates on pitch and yaw before the liver moves give the loop as it is:
    the delay to the control period, the lag within 5%, the encoders' positions fitted over 95%."""
    metrics, sim = runs["predictive"]
    assert sim.believed_delay_s == pytest.approx(0.12) and sim.believed_lag_s != pytest.approx(0.02, rel=0.05)
    assert metrics["loop_delay_s"] == pytest.approx(0.08, abs=1e-9)
    assert metrics["loop_lag_s"] == pytest.approx(0.02, rel=0.05) and metrics["loop_fit_percent"] > 95
    assert metrics["loop_validation_percent"] > 95     # the last third, predicted by a fit to the rest
    assert sim.lead_s == pytest.approx(metrics["loop_delay_s"] + metrics["loop_lag_s"])


def test_the_image_jacobian_is_identified_from_the_excitation(runs, make_sim):
    """The excitation's 20 frames (pitch and yaw a random walk of 4-10 mrad, the liver still) fit
    the mark's pixel motion per joint within 3% of the true Jacobian (1.2% measured on seed 0);
    the model's, from the believed intrinsics, holder and the 10% wrong depth estimate, is
    further off (6.9%)."""
    metrics, _ = runs["predictive"]
    assert metrics["jacobian_source"] == "identified" and metrics["jacobian_error"] < 0.03
    model = make_sim("breathing_laparoscope", "run.duration_s=0.9", "controller.jacobian='model'").run()
    assert model["jacobian_source"] == "model" and model["jacobian_error"] > 2 * metrics["jacobian_error"]


def test_drives_behind_a_velocity_loop_are_identified_as_second_order(make_sim):
    """The holder's axes behind computed torque (robot.drive = "velocity_loop", kinematics/axes.py):
    a PI velocity loop of gain 1 / 20 ms and integral time 50 ms, the true inertia 1.3x the
    modelled one, viscous friction 5/s, so that H(s)'s mean lag is (r K_p + beta) T_i / (r K_p) -
    T_i = 6.5 ms. One lag fits the 5 s excitation's record under 90%; the second order
    (identification/linear.py) fits it, its lead the 80 ms delay plus that mean lag (6.50 ms
    measured)."""
    sim = make_sim("breathing_laparoscope", "run.duration_s=5.1", "controller.excitation_s=5", "controller.jacobian='model'",
                   "robot.drive='velocity_loop'",
                   "robot.integral_time_s=0.05", "robot.inertia_ratio=1.3", "robot.viscous_friction=5")
    metrics = sim.run()
    k = 1 / 0.02 / 1.3
    assert metrics["loop_order"] == 2 and metrics["loop_fit_percent"] > 98
    assert metrics["loop_delay_s"] == pytest.approx(0.08, abs=1e-9)
    assert metrics["loop_lag_s"] == pytest.approx((k + 5.0) * 0.05 / k - 0.05, rel=0.05)


def test_a_velocity_loop_without_a_gain_is_a_one_line_error():
    """laparoscope_centering's drives are ideal (time_constant_s 0): no gain for a velocity loop."""
    message = load_error("laparoscope_centering", "robot.drive='velocity_loop'")
    assert "robot.time_constant_s" in message and "velocity_loop" in message


def test_an_excitation_too_short_to_identify_from_is_a_one_line_error():
    message = load_error("breathing_laparoscope", "controller.excitation_s=0.2")
    assert "controller.excitation_s" in message and "10 control periods" in message


def test_prediction_beats_feedback_alone_with_the_same_gain(runs):
    predictive, feedback = runs["predictive"][0], runs["feedback"][0]
    assert feedback["residual_ratio"] > 1.5 * predictive["residual_ratio"]


def test_a_hidden_mark_holds_the_scope_still_and_tracking_resumes(make_sim):
    """The mark taken off the organ for 1 s: the frames report it lost, the controller holds the
    joints still (after its stale_s and the drives' lag), no NaN reaches them; put back, the
    controller resumes."""
    sim = make_sim("breathing_laparoscope", "run.duration_s=9.0")
    sim.run(6.0)
    body, rMb = sim.organ.bodies.pop()
    away = np.eye(4)
    away[2, 3] = -10.0
    sim.scene.set_pose(body, away)                                             # far below the world
    lost_before = int(np.isnan(np.array(sim.measured_px)[:, 0]).sum())
    q_start = sim.plant.q.copy()
    sim.run(0.4)                                                               # stale, then the drives settle
    q_held = sim.plant.q.copy()
    sim.run(0.6)
    assert np.abs(sim.plant.q - q_held).max() < 1e-6 and np.all(np.isfinite(sim.plant.q))  # the drives' lag decaying
    assert np.abs(q_held - q_start).max() < 0.05                               # it did not run away first
    assert int(np.isnan(np.array(sim.measured_px)[:, 0]).sum()) - lost_before >= 20
    sim.organ.bodies.append((body, rMb))
    sim.run(2.0)
    assert np.abs(sim.plant.q - q_held).max() > 0.01                                 # moving again
    err = np.linalg.norm(np.array(sim.true_px[-10:]) - sim.desired_px, axis=1)
    # following the mark again, the prediction trusted (the hidden second was coasted over): 14.9 px
    # at most measured, against the mark's image motion alone of 24 px RMS
    assert err.max() < 25.0


def test_flashers_on_a_moving_organ_are_a_one_line_error(make_sim):
    with pytest.raises(ScenarioError, match="phantom.flashers: expected none on a moving organ"):
        make_sim("breathing_laparoscope", "phantom.flashers=[[0.0, 0.0, 7.0]]")
