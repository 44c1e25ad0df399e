"""Heart tracking (issue: physiological motion): Krupa's instrument over the beating (10 mm peak to
peak), breathing (12 mm) heart at 500 Hz with a 2-sample loop delay. On a 12 s run (the suite's;
the scenario's 21 s run with its +10% rate step, over seeds and rates, is `make robustness`,
ROBUSTNESS.md): the heart's rate is found and locked, the predicted motion as a reference
correction beats feedback alone at the same gain over the whole compensated run; a mark it
cannot see leaves it in Krupa's last stage; bad keys are one-line errors."""

import re

import numpy as np
import pytest

from surgisim.errors import ScenarioError
from conftest import entity_rows, load_error, record_briefly, run_metrics

SCENARIO = "heart_tracking"
SHORT = "run.duration_s=12"


@pytest.fixture(scope="module")
def predictive():
    return run_metrics(SCENARIO, SHORT)


@pytest.fixture(scope="module")
def feedback():
    return run_metrics(SCENARIO, "controller.mode='feedback'", SHORT)


def test_the_heart_rate_is_locked_and_the_tip_follows_the_heart(predictive):
    """Seed 0, 12 s (3 s to 12 s scored), the default calibration errors: residual 0.096 of the
    motion over the whole compensated run (feedback's law until the prediction has earned trust,
    0.9 s from the take-over at 1.5 s, 0.4 s into the motion), rate within 1.0% of the last two
    beats'; the target measured to 0.27 mm RMS (0.23 with the calibration exact)."""
    assert predictive["mode"] == "predictive" and predictive["final_stage"] == "track"
    assert predictive["rms_disturbance_mm"] > 2.0            # the target really moves (2.87 mm RMS over 11-12 s)
    assert predictive["residual_ratio_whole"] <= 0.12
    assert predictive["target_error_mm"] <= 0.35
    assert predictive["freq_error_ratio"] < 0.02
    assert predictive["time_unlocked_s"] < 1.5
    assert predictive["rejected_commands"] == 0 and predictive["mark_lost_frames"] == 0
    # the lead from the loop as identified over Krupa's stages, not as believed (calibration.py):
    # the scenario's 2 ms compute delay and 4 ms drives
    assert predictive["loop_delay_s"] == pytest.approx(0.002, abs=1e-9)
    assert predictive["loop_lag_s"] == pytest.approx(0.004, rel=0.05) and predictive["loop_fit_percent"] > 95
    assert predictive["loop_validation_percent"] > 90  # the last third, predicted by a fit to the rest
    # within the scenario's fast drives (velocity_limit above the URDF's) and the joints' limits
    assert predictive["joint_limit_violations"] == 0 and predictive["velocity_limit_violations"] == 0


def test_prediction_beats_feedback_alone(predictive, feedback):
    """The same 12 s, the same gain, after the settling time (11-12 s): feedback 0.404, predictive
    0.130 (3.12x); over the whole compensated run 0.231 against 0.096 (2.41x)."""
    assert feedback["mode"] == "feedback" and feedback["settle_s"] == predictive["settle_s"]
    assert feedback["residual_ratio"] >= 2.4 * predictive["residual_ratio"]
    assert feedback["residual_ratio_whole"] >= 1.9 * predictive["residual_ratio_whole"]


def test_an_unseen_mark_leaves_the_instrument_in_krupas_last_stage(make_sim):
    """No mark of the hue looked for: no sample, no take-over; the stages hold, no NaN."""
    sim = make_sim(SCENARIO, "target_vision.hue=60")
    metrics = sim.run(2.0)
    assert sim.compensator is None and metrics["final_stage"] == "position"
    assert np.all(np.isfinite(sim.plant.q)) and metrics["rejected_commands"] == 0


@pytest.mark.parametrize("override, message", [
    ("controller.mode='open_loop'", "controller.mode: expected one of"),
    ("tracking.harmonics=[3]", "tracking.harmonics: expected a list of 2"),
    ("target.radius_m=0", "target.radius_m: expected"),
])
def test_bad_keys_are_one_line_errors(override, message):
    assert re.search(message, load_error(SCENARIO, override))


def test_a_short_run_records_the_tracking(tmp_path, make_sim):
    sim = record_briefly(make_sim, SCENARIO, tmp_path / "heart.rrd", 1.7)    # past the take-over at 1.5 s
    assert sim.compensator is not None and (tmp_path / "heart.rrd").stat().st_size > 10_000
    rows = entity_rows(tmp_path / "heart.rrd")
    for entity in ("/plots/target/measured", "/plots/target/predicted", "/plots/residual", "/plots/rates"):
        assert rows[entity] > 20, entity        # one a laser frame for the 0.2 s of tracking (50 frames)


def test_a_take_over_on_a_moving_heart_is_a_one_line_error():
    assert "tracking.start_s: expected at most motion.start_s" in load_error(SCENARIO, "tracking.start_s=2.5")


def test_a_mark_off_the_heart_is_a_one_line_error(make_sim):
    with pytest.raises(ScenarioError, match="target.position_m: expected a point above the phantom") as info:
        make_sim(SCENARIO, "target.position_m=[0.5, 0.5]")
    assert "\n" not in str(info.value)
