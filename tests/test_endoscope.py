"""The flexible endoscope on the breathing liver (issue: cable-driven flexible endoscope): the
scenario passes from the command line, repetitive control learns the breathing through 4.9
degrees of backlash within 4 periods (staying converged) and beats the proportional law alone, the open-loop
Jacobian is within 15% of the true one, bad keys are one-line errors, and a run records."""

import re

import numpy as np
import pytest

from conftest import cli_metrics, load_error, record_briefly, run_metrics
from surgisim.errors import ScenarioError

SCENARIO = "endoscope_breathing"


@pytest.fixture(scope="module")
def repetitive(tmp_path_factory):
    """The acceptance run, from the command line (its [expect] holds: exit 0)."""
    return cli_metrics(SCENARIO, tmp_path_factory.mktemp("endoscope"), 1800)   # guards a hang: about 7 s idle


@pytest.fixture(scope="module")
def proportional():
    return run_metrics(SCENARIO, "controller.mode='proportional'")


def test_repetitive_control_learns_the_breathing_within_four_periods(repetitive):
    """Seeds 0-9 measured: residual 0.045-0.091 after learning, converged in 3 periods."""
    assert repetitive["mode"] == "repetitive" and repetitive["backlash_compensation"] == "on"
    assert repetitive["rms_disturbance_px"] > 5.0                 # the liver really moves in the image
    assert repetitive["residual_ratio"] <= 0.12
    assert repetitive["periods_to_converge"] is not None and repetitive["periods_to_converge"] <= 4
    assert len(repetitive["residual_ratio_per_period"]) >= 5
    # the controller's own estimate within 5% of the nominal 3.33 s (drifting 2%; 3.23-3.39 s over
    # seeds 0-9), a band that leaves out its prior (0.28 Hz: 3.57 s, 7% off)
    assert abs(repetitive["estimated_period_s"] - 1 / 0.3) < 0.05 / 0.3
    assert repetitive["features_lost_frames"] == 0
    assert repetitive["joint_limit_violations"] == 0                # the bending within the section's stop


def test_repetitive_control_is_three_times_better_than_proportional_after_learning(repetitive, proportional):
    assert proportional["mode"] == "proportional" and proportional["periods_to_converge"] is None
    assert proportional["residual_ratio"] >= 3 * repetitive["residual_ratio"]


@pytest.mark.parametrize("seed", [1, 2])
def test_repetitive_control_learns_within_four_periods_for_other_seeds(seed):
    """Other breathing draws (phase, drift, depth and period per cycle) and image noise: the same bounds."""
    metrics = run_metrics(SCENARIO, f"run.seed={seed}")
    assert metrics["periods_to_converge"] is not None and metrics["periods_to_converge"] <= 4
    assert metrics["residual_ratio"] <= 0.12 and metrics["features_lost_frames"] == 0


def test_identified_jacobian_and_chain(repetitive):
    assert repetitive["jacobian_relative_error"] < 0.15
    assert repetitive["tip_arc_error_m"] < 1e-9                    # the Gauss chain is the arc


@pytest.mark.parametrize("override, message", [
    ("motion.start_s=1.0", "motion.start_s: expected the organ still until the identification is over"),
    ("controller.rate_hz=12.5", "controller.rate_hz: expected camera.rate_hz"),
    ("controller.q_taps=6", "controller.q_taps: expected an odd number"),
])
def test_bad_keys_are_one_line_errors(override, message):
    assert re.search(message, load_error(SCENARIO, override))


@pytest.mark.parametrize("override, message", [
    ("endoscope.roll_deg=200", r"endoscope.roll_deg: expected a value within the URDF's joint limits -180 .. 180, got 200"),
    ("endoscope.insertion_m=0.4", r"endoscope.insertion_m: expected a value within the URDF's joint limits 0 .. 0.3, got 0.4"),
])
def test_a_held_joint_beyond_the_urdfs_limits_is_refused(make_sim, override, message):
    with pytest.raises(ScenarioError, match=message):
        make_sim(SCENARIO, override)


def test_a_short_run_records(tmp_path, make_sim):
    path = tmp_path / "endoscope.rrd"
    record_briefly(make_sim, SCENARIO, path, 1.0)
    assert path.stat().st_size > 10_000


def test_a_failed_identification_holds_the_motors_instead_of_driving_away(make_sim):
    """No preload and no compensation: the backlash takes up the identification steps; the servo
    reports the failure and the motors stay where the identification left them."""
    sim = make_sim(SCENARIO, "controller.identify_preload_rad=0.0", "controller.backlash_compensation='off'",
                   "run.duration_s=6.0")
    metrics = sim.run()
    assert metrics["final_stage"] == "failed" and "backlash took it up" in sim.controller.failure
    assert metrics["jacobian_relative_error"] is None
    held = sim.controller.q_cmd.copy()
    sim.run(1.0)
    assert np.array_equal(sim.controller.q_cmd, held)
