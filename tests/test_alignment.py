"""Alignment task: a fixed camera guides the instrument's marker onto the line through two
landmarks, then along it to a point (point-to-line, then point-to-point with the line
maintained), with an uncalibrated Jacobian (issue: visual servoing toolkit)."""

import pytest

from surgisim.errors import ScenarioError
from surgisim.scenario import load
from surgisim.viz.alignment import AlignmentRecorder
from conftest import entity_rows


def test_marker_reaches_the_line_then_the_point_while_staying_on_the_line(make_sim, tmp_path):
    recorder = AlignmentRecorder(tmp_path / "alignment.rrd", image_hz=5.0)
    sim = make_sim("alignment_task", recorder=recorder)
    metrics = sim.run()
    recorder.close()
    line_error, point_error = metrics["stage_errors_px"]      # true errors when each stage ended
    assert line_error < 1.0 and point_error < 1.0
    assert metrics["stage_done_s"][0] < metrics["stage_done_s"][1]
    assert metrics["final_stage"] == "done" and metrics["final_error_px"] < 1.0
    assert metrics["maintained_error_max_px"] < 3.0           # stayed near the line while sliding along it
    assert metrics["features_lost_frames"] == 0 and metrics["landmark_held_frames"] > 0
    assert metrics["joint_limit_violations"] == 0 and metrics["velocity_limit_violations"] == 0
    rows = entity_rows(tmp_path / "alignment.rrd")
    for entity in ("/world/camera/image", "/world/camera/image/features", "/world/camera/image/line",
                   "/plots/stage_error/0", "/plots/stage_error/1", "/world/landmark_a"):
        assert rows[entity] > 0, entity


@pytest.mark.parametrize("text, message", [
    ('line = ["landmark_a", "landmark_c"]', "sequence[0].line: expected a list of 2 feature names"),
    ('line = ["landmark_a", "landmark_b"]\nhodl = 3', "sequence[0].hodl: unknown key"),
])
def test_a_bad_sequence_is_a_one_line_error(tmp_path, text, message):
    source = (load("alignment_task").source)
    original = open(source).read()
    bad = original.replace('line = ["landmark_a", "landmark_b"]\ndone_px = 0.5', text + "\ndone_px = 0.5", 1)
    assert bad != original
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[")) as info:
        load(str(path))
    assert "\n" not in str(info.value)


def test_a_landmark_off_the_phantom_is_a_one_line_error(make_sim):
    with pytest.raises(ScenarioError, match=r"marks.landmark_b_m: expected a point above the phantom"):
        make_sim("alignment_task", "marks.landmark_b_m=[3.0, 3.0]")


def test_a_sequence_that_does_not_use_the_marker_is_a_one_line_error(tmp_path):
    original = open(load("alignment_task").source).read()
    bad = original.replace('point = "marker"\ntarget = "landmark_b"', 'point = "landmark_a"\ntarget = "landmark_b"', 1)
    assert bad != original
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    with pytest.raises(ScenarioError, match=r"sequence\[1\]: expected alignments that use 'marker'"):
        load(str(path))


def test_a_sequence_ending_with_a_guarded_move_runs_and_holds(tmp_path, make_sim):
    original = open(load("alignment_task").source).read()
    path = tmp_path / "move_last.toml"
    path.write_text(original.replace("[run]", "[[sequence]]\nmove = [0.0, 0.05]\nmax_s = 0.2\n\n[run]", 1))
    sim = make_sim(str(path), "run.duration_s=7.0")
    metrics = sim.run()
    assert metrics["final_stage"] == "done" and metrics["final_error_px"] < 1.0
