"""User mistakes give one line naming the file, the key and what was expected."""
import subprocess
import sys

import pytest

from surgisim import ROOT
from surgisim.cli import main
from surgisim.scenario import ScenarioError, load

BASE = (ROOT / "scenarios" / "laparoscope_centering.toml").read_text()


def write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


def error_of(*args, **kwargs) -> str:
    with pytest.raises(ScenarioError) as info:
        load(*args, **kwargs)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_the_default_scenario_is_valid():
    sc = load("laparoscope_centering")
    assert sc.controller.gain > 0 and sc.expect


def test_malformed_toml_names_the_file(tmp_path):
    path = write(tmp_path, BASE.replace("[camera]", "[camera"))
    message = error_of(path)
    assert message.startswith(path) and "not valid TOML" in message


def test_unknown_key_suggests_the_nearest(tmp_path):
    path = write(tmp_path, BASE.replace("compute_delay_s = ", "compute_delay = "))
    message = error_of(path)
    assert path in message and "controller.compute_delay" in message and "'compute_delay_s'" in message


def test_unknown_section_suggests_the_nearest(tmp_path):
    message = error_of(write(tmp_path, BASE.replace("[vision]", "[visoin]")))
    assert "[visoin]" in message and "'vision'" in message


@pytest.mark.parametrize("override, key, expected", [
    ("controller.gain=-1", "controller.gain", "a finite number >= 0"),
    ("camera.fx=nan", "camera.fx", "a finite number > 0"),
    ("camera.width=12.5", "camera.width", "an integer"),
    ("controller.interaction='currant'", "controller.interaction", "one of"),
    ("robot.q0=[0, 0]", "robot.q0", "a list of 4 finite numbers"),
    ("camera.rate_hz=33", "camera.rate_hz", "whole number of run.physics_dt_s"),
    ("camera.far_m=0.001", "camera.far_m", "> camera.near_m"),
    ("phantom.organ_mesh='phantoms/missing.obj'", "phantom.organ_mesh", "file not found"),
    ("robot.urdf='robots/nope.urdf'", "robot.urdf", "file not found"),
    ("expect.final_error_px='small'", "expect.final_error_px", 'a criterion like "< 0.5"'),
    ("camera.cx=400", "camera.cx", "a principal point inside the image"),
    ("robot.q0=[]", "robot.q0", "a list of 4 finite numbers"),
    ("controller.dof=3", "controller.dof", "one of 2, 4"),
    ("calibration.focal_error=0.6", "calibration.focal_error", "<= 0.5"),
    ("laser.aim_m=[0.06, 0.04, 0.16]", "laser.aim_m", "a point other than laser.origin_m"),
    ("run.duration_s=0.01", "run.duration_s", "more than camera.latency_s"),
    ("phantom.organ_texture='phantoms/liver.obj'", "phantom.organ_texture", "an image file"),
    ("expect.final_eror_px='< 0.5'", "expect.final_eror_px", "did you mean 'final_error_px'"),
    ("controller.desired_px=[10, 500]", "controller.desired_px", "a pixel inside the 320x240 image"),
])
def test_bad_values_name_the_key_and_what_was_expected(override, key, expected):
    message = error_of("laparoscope_centering", (override,))
    assert "laparoscope_centering.toml" in message and key in message and expected in message, message


def test_out_of_limit_start_and_unknown_camera_frame(make_sim):
    with pytest.raises(ScenarioError, match=r"robot.q0: expected values within the joint limits"):
        make_sim("laparoscope_centering", "robot.q0=[0, 0, 0.5, 0]")
    with pytest.raises(ScenarioError, match=r"robot.camera_frame: no link 'camera_45deg'.*camera_0deg, camera_30deg"):
        make_sim("laparoscope_centering", "robot.camera_frame='camera_45deg'")


@pytest.mark.parametrize("key, text", [
    ("robot.urdf", "<robot name='broken'><link name='a'>"),
    ("phantom.organ_mesh", "this is not a mesh\n"),
])
def test_files_that_exist_but_do_not_load_give_one_line(tmp_path, make_sim, key, text):
    bad = tmp_path / ("bad.urdf" if key == "robot.urdf" else "bad.obj")
    bad.write_text(text)
    with pytest.raises(ScenarioError) as info:
        make_sim("laparoscope_centering", f"{key}='{bad}'")
    message = str(info.value)
    assert "\n" not in message and "laparoscope_centering.toml" in message and key.split(".")[0] in message


def test_bad_override_syntax_and_unknown_scenario():
    assert "expected section.key=value" in error_of("laparoscope_centering", ("gain=3",))
    assert "did you mean 'laparoscope_centering'" in error_of("laparoscope_centring")


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    code = main(["run", write(tmp_path, BASE.replace("compute_delay_s = ", "compute_delay = ")), "--no-record"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("surgisim: error:") and "controller.compute_delay" in err[0]


def test_console_script_gives_no_traceback(tmp_path):
    exe = ROOT / ".venv" / "bin" / "surgisim"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "surgisim.cli"]
    out = subprocess.run(cmd + ["run", "laparoscope_centering", "--set", "camera.fx=-3", "--no-record"],
                         capture_output=True, text=True, timeout=600)   # guards a hang: 3 s idle
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and out.stderr.strip().count("\n") == 0
    assert "--set camera.fx=-3: expected a finite number > 0" in out.stderr   # the option, not the file


@pytest.mark.parametrize("option, path, message", [
    ("--metrics", "/nonexistent/dir/m.json", "expected a file in an existing folder"),
    ("--metrics", "/", "expected a file in an existing folder"),        # a folder, refused before the run too
    ("--record", "/dev/null/x.rrd", "cannot create its folder"),
])
def test_output_paths_are_checked_before_the_run(capsys, option, path, message):
    code = main(["run", "laparoscope_centering", option, path] + (["--no-record"] if option == "--metrics" else []))
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0]


def test_a_malformed_option_is_one_line_and_exits_2(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["run", "laparoscope_centering", "--seed", "abc"])
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2
    assert err == ["surgisim run: error: argument --seed: invalid int value: 'abc' (--help for the usage)"]


def test_a_recording_folder_is_created(tmp_path):
    target = tmp_path / "new" / "folder" / "run.rrd"
    assert main(["run", "laparoscope_centering", "--duration", "0.1", "--record", str(target)]) == 1  # too short to pass
    assert target.stat().st_size > 0


def test_cli_lists_scenarios(capsys):
    assert main(["list"]) == 0
    assert "laparoscope_centering" in capsys.readouterr().out


def test_infinite_values_are_rejected():
    assert "camera.latency_s" in error_of("laparoscope_centering", ("camera.latency_s=inf",))


def test_a_two_sided_criterion_holds_only_within_its_tolerance():
    from surgisim.scenario import load

    criterion = next(c for c in load("visp_four_points").expect if c.metric == "iterations_constant")
    assert (criterion.op, criterion.value, criterion.tolerance) == ("+-", 191.0, 3.0)
    assert criterion.holds({"iterations_constant": 194}) and criterion.holds({"iterations_constant": 188})
    assert not criterion.holds({"iterations_constant": 195}) and not criterion.holds({"iterations_constant": 172})
    assert not criterion.holds({"iterations_constant": None})


# Found by fuzzing the bundled scenarios and running their mutants (tests/test_fuzz.py); each test's
# comment says what the input did before.
def scenario_text(name: str) -> str:
    """A bundled scenario's text, to change one line of."""
    return (ROOT / "scenarios" / f"{name}.toml").read_text()


def test_a_task_that_is_not_a_string_is_named(tmp_path):
    message = error_of(write(tmp_path, 'task = ["centering"]\n'))   # was TypeError: unhashable type: 'list'
    assert "task: expected one of 'alignment'" in message and "got ['centering']" in message


def test_a_stage_error_that_is_not_a_string_is_named(tmp_path):
    text = scenario_text("alignment_task").replace('error = "point_to_line"\npoint', 'error = {}\npoint', 1)
    message = error_of(write(tmp_path, text))   # was TypeError: unhashable type: 'dict'
    assert "sequence[0].error: expected one of 'point_to_point'" in message and "got {}" in message


@pytest.mark.parametrize("before, after, fragment", [
    ("[vision]", '[vision]\n"a\\nb" = 1', "unknown key vision.'a\\nb'"),
    ("[vision]", '["a\\nb"]\n[vision]', "unknown section ['a\\nb']"),
    ("[expect]", '[expect]\n"a\\nb" = "< 1"', "unknown metric expect.'a\\nb'"),
    ('organ_mesh = "phantoms/liver.obj"', 'organ_mesh = "a\\nb.obj"', "file not found: 'a\\nb.obj' (looked for '"),
])
def test_names_with_a_newline_keep_the_message_on_one_line(tmp_path, before, after, fragment):
    message = error_of(write(tmp_path, BASE.replace(before, after)))   # was two lines (error_of checks one)
    assert fragment in message, message


def test_a_stage_key_with_a_newline_keeps_the_message_on_one_line(tmp_path):
    text = scenario_text("alignment_task").replace("done_px = 0.5\nhold = 5", 'done_px = 0.5\n"a\\nb" = 5', 1)
    assert "sequence[0].'a\\nb': unknown key" in error_of(write(tmp_path, text))   # was two lines


@pytest.mark.parametrize("before, after, fragment", [
    ("fx = 280.0", f"fx = {10**400}", "camera.fx: expected a finite number > 0 and <= 1e+06, got 1000"),
    ("q0 = [0.1,", f"q0 = [{10**400},", "robot.q0: expected a list of 4 finite numbers, got [1000"),
    ("highlights = [[-0.012,", f"highlights = [[{10**400},",
     "phantom.highlights: expected a list of [number, number, number] rows"),
])
def test_an_integer_too_large_for_a_float_is_not_finite(tmp_path, before, after, fragment):
    message = error_of(write(tmp_path, BASE.replace(before, after)))   # was OverflowError
    assert fragment in message, message[:200]


def test_a_path_of_no_such_users_home_is_not_found(tmp_path):
    message = error_of(write(tmp_path, BASE.replace('"phantoms/liver.obj"', '"~no-such-user/liver.obj"')))
    assert "phantom.organ_mesh: file not found: '~no-such-user/liver.obj'" in message   # was RuntimeError


@pytest.mark.parametrize("scenario, before, after, fragment", [
    ("laparoscope_centering", "rate_hz = 50.0\nlatency_s", "rate_hz = 5e-324\nlatency_s",
     "camera.rate_hz: expected a period that is a whole number of run.physics_dt_s (0.002 s), got inf s"),
    ("laparoscope_centering", "latency_s = 0.02", "latency_s = 1e308",
     "camera.latency_s: expected a period that is a whole number of run.physics_dt_s"),
    ("berry_navigation", "latency_s = 0.04", "latency_s = 1e308",
     "camera.latency_s: expected a whole number of camera periods"),
    ("krupa_retrieval", "identify_time_s = 0.4", "identify_time_s = 1e308",
     "controller.identify_time_s: expected a whole number of control periods"),
])
def test_an_infinite_count_of_steps_is_not_whole(tmp_path, scenario, before, after, fragment):
    text = scenario_text(scenario)
    assert before in text
    message = error_of(write(tmp_path, text.replace(before, after, 1)))   # was OverflowError
    assert fragment in message, message


@pytest.mark.parametrize("rule", ["< nan", "<= inf", "nan +- 1", "1 +- inf", "== 1e400"])
def test_a_criterion_on_a_number_that_is_not_finite_is_refused(rule):
    message = error_of("laparoscope_centering", (f"expect.final_error_px='{rule}'",))   # was accepted
    assert f"expect.final_error_px: expected a criterion like \"< 0.5\" or \"191 +- 3\", got '{rule}'" in message


def test_an_override_into_a_value_that_is_not_a_table_names_the_file(tmp_path):
    path = write(tmp_path, "camera = 3\n")
    message = error_of(path, ("camera.fx=300",))   # was TypeError: 'int' object does not support item assignment
    assert message == f"{path}: camera: expected a [camera] table, got 3"


def test_an_endoscope_patch_whose_template_leaves_the_image_is_refused_at_load():
    # was loaded, then the first frame failed: "vision.patch_px: the 24 px template around (79.5, 10.3) leaves ..."
    message = error_of("endoscope_breathing", ("camera.cy=10.3",))
    assert ("vision.patch_px (empty: camera.cx, camera.cy): expected a centre whose vision.template_px (24 px) "
            "template lies inside the 160x120 image, got [79.5, 10.3]") in message
    assert "vision.patch_px: expected a centre" in error_of("endoscope_breathing", ("vision.patch_px=[150, 60]",))


@pytest.mark.parametrize("scenario, override, fragment", [
    ("krupa_retrieval", "camera.eye_m=[1e308, 0, 0.18]",
     "camera.target_m: expected a point at a finite distance from camera.eye_m [1e+308, 0.0, 0.18]"),
    ("berry_navigation", "start.target_m=[0, -1e200, 0]", "start.target_m: expected a point at a finite distance"),
])
def test_a_camera_whose_view_distance_overflows_is_refused(scenario, override, fragment):
    assert fragment in error_of(scenario, (override,))   # was loaded, then LinAlgError (singular) in look_at


def test_a_focal_length_the_renderer_cannot_rasterise_is_refused():
    # was loaded, then the first frame never finished rendering (PyBullet's tiny renderer, fx >= 1e9)
    message = error_of("laparoscope_centering", ("camera.fx=1e9",))
    assert "camera.fx: expected a finite number > 0 and <= 1e+06, got 1000000000.0" in message


@pytest.mark.parametrize("scenario, override, fragment", [
    # each was loaded, then raised inside the run (OverflowError in a deque's length, AxisError)
    ("breathing_laparoscope", "controller.compute_delay_s=1e30",
     "controller.compute_delay_s: expected less than run.duration_s (26 s) so that a command acts, got 1e+30"),
    ("laparoscope_centering", "controller.compute_delay_s=5.0",
     "controller.compute_delay_s: expected less than run.duration_s (5 s)"),
    ("endoscope_breathing", "controller.period_max_s=1e30", "controller.period_max_s: expected a finite number > 0 and <= 60"),
    ("discrete_delay", "start.xyz_m=[1e30, 0, 1]", "start.xyz_m: expected a list of 3 finite numbers, each >= -1000"),
    ("visp_four_points", "start.thetau_deg=[1e30, 0, 0]", "start.thetau_deg: expected a list of 3 finite numbers"),
])
def test_values_that_broke_a_run_are_refused_when_loaded(scenario, override, fragment):
    assert fragment in error_of(scenario, (override,))
