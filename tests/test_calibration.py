"""Calibration beliefs (surgisim/calibration.py): the controllers' models lie apart from the
truth by the [calibration] table's errors, and each error acts on a law as its model predicts."""
import numpy as np
import pytest

from conftest import rotation_angle, run_metrics, true_error
from test_centering import decay_rate, kinematic_sim, true_depth

#: Every error but the focal length's zero.
ONLY_FOCAL = ("calibration.principal_point_error_px=0", "calibration.registration_error_m=0",
              "calibration.registration_error_deg=0", "calibration.trocar_error_m=0", "calibration.trocar_error_deg=0")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_believed_camera_lies_off_the_rendered_one(make_sim, seed):
    """Centering (eye-in-hand): the camera pose of the controller's holder model (Pinocchio, from
    the believed trocar frame and hand-eye transform) against PyBullet's rendered camera. The
    default errors (trocar 2 mm and 0.5 deg, hand-eye 1 mm and 0.5 deg, 12 cm of shaft between
    them) put it 1-5 mm and up to 1 deg off; with calibration.scale = 0 the two agree."""
    sim = make_sim("laparoscope_centering", f"run.seed={seed}")
    E = np.linalg.inv(sim.plant.camera_pose()) @ sim.model.tool_pose(sim.plant.q)
    assert 0.5e-3 < np.linalg.norm(E[:3, 3]) < 5e-3
    assert 0.01 < np.degrees(rotation_angle(E[:3, :3])) <= 1.0 + 1e-9
    ideal = make_sim("laparoscope_centering", f"run.seed={seed}", "calibration.scale=0")
    E = np.linalg.inv(ideal.plant.camera_pose()) @ ideal.model.tool_pose(ideal.plant.q)
    assert np.abs(E - np.eye(4)).max() < 1e-9


def test_a_focal_belief_scales_the_convergence_rate(make_sim):
    """Point IBVS with the true depth: J_hat = (1 + e) J for a focal belief fx (1 + e), so the error
    decays at lambda / (1 + e): 10% over and 10% under give rates in the ratio 1.1 / 0.9 = 1.22."""
    gain, Z = 2.0, true_depth(make_sim)
    rates = {}
    for signs in ("plus", "minus"):
        sim = kinematic_sim(make_sim, f"controller.gain={gain}", f"controller.depth_m={Z}", "calibration.scale=1", "calibration.focal_error=0.1",
                            f"calibration.signs='{signs}'", *ONLY_FOCAL)
        sim.run(3.0)
        rates[signs] = decay_rate(sim, 1.0, 0.6 * true_error(sim)[0])
    assert rates["minus"] / rates["plus"] == pytest.approx(1.1 / 0.9, rel=0.05), rates


class Stamps:
    """An observer keeping each delivered frame's true exposure time, the time the controller was
    told (its measurement's), and the frame's image."""

    def __init__(self):
        self.true, self.told, self.images = [], [], []

    def frame(self, sim, frame, measurement):
        self.true.append(frame.t)
        self.told.append(measurement.t)
        self.images.append(frame.image)


def stamped_run(make_sim, *overrides) -> Stamps:
    sim = make_sim("laparoscope_centering", "camera.rate_hz=100", "controller.rate_hz=100", *overrides)
    stamps = Stamps()
    sim.attach(stamps)
    sim.run(2.0)
    return stamps


def test_the_controller_sees_each_frame_at_its_jittered_timestamp(make_sim):
    """The measurements carry the camera's timestamp, the exposure time off by a Gaussian error of
    timestamp_jitter_s (1 ms here, 200 frames: the sample's standard deviation within 15%, its mean
    within 4 standard errors of 0); the jitter's draws leave the image noise's as they were, and
    with calibration.scale = 0 the stamps are the exposure times."""
    jittered = stamped_run(make_sim, "calibration.timestamp_jitter_s=0.001")
    error = np.array(jittered.told) - np.array(jittered.true)
    assert len(error) >= 190
    assert 0.85e-3 < error.std() < 1.15e-3, error.std()
    assert abs(error.mean()) < 4 * 1e-3 / np.sqrt(len(error)), error.mean()
    exact = stamped_run(make_sim, "calibration.scale=0")
    np.testing.assert_array_equal(exact.told, exact.true)
    np.testing.assert_array_equal(jittered.images[0], exact.images[0])


def test_centering_converges_with_large_calibration_errors():
    """Focal 10% off, the trocar 3 mm off, the depth estimate twice the truth (issue 15's
    acceptance; seeds 0-4 in ROBUSTNESS.md): still below half a pixel."""
    m = run_metrics("laparoscope_centering", "calibration.focal_error=0.1", "calibration.trocar_error_m=0.003",
                    "controller.depth_m=0.1")
    assert m["final_error_px"] < 0.5, m


@pytest.mark.parametrize("signs", ["minus", "plus"])
def test_the_endoscope_identifies_its_backlash_from_a_believed_one_30_percent_off(signs):
    """The reversal test (control/endoscope_servo.py) measures the play the calibrated backlash
    only sizes: belief 0.7x or 1.3x, identified within 5% (measured 0.5-2.6% on seeds 0-4), and
    the repetitive law converges as with the truth."""
    m = run_metrics("endoscope_breathing", "calibration.backlash_error=0.3", f"calibration.signs='{signs}'")
    assert m["backlash_estimate_error"] < 0.05
    assert m["periods_to_converge"] is not None and m["periods_to_converge"] <= 4 and m["residual_ratio"] <= 0.12
