"""The command line's papercuts: a closed pipe, options blamed for their own mistakes, a recording
per run, imports that wait until a simulation needs them, snapshots."""
import os
import re
import subprocess
import sys

import cv2
import numpy as np
import pytest

from surgisim import cli
from surgisim.cli import main
from surgisim.scenario import load
from surgisim.tasks.breathing import settle_s


def one_line_error(capsys) -> str:
    """The run's one error line; the renderer's line, printed once a process when the first scene
    is built (world/gl_renderer.py), aside: whether it shows depends on the tests run before."""
    err = [line for line in capsys.readouterr().err.strip().splitlines() if not line.startswith("surgisim: renderer ")]
    assert len(err) == 1 and err[0].startswith("surgisim: error: "), err
    return err[0][len("surgisim: error: "):]


def test_a_closed_pipe_ends_quietly():
    """surgisim list | head -3: the reader has gone before the output is written."""
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run([sys.executable, "-m", "surgisim.cli", "list"], stdout=write, stderr=subprocess.PIPE,
                              text=True, timeout=600)   # guards a hang: 1 s idle
    finally:
        os.close(write)
    assert done.returncode == cli.EXIT_BROKEN_PIPE == 141
    assert done.stderr == ""


@pytest.mark.parametrize("args, expected", [
    (["run", "heart_tracking", "--set", "motion.heart_hzz=1.6"],
     "--set motion.heart_hzz=1.6: unknown key motion.heart_hzz (did you mean 'heart_hz'?)"),
    (["run", "laparoscope_centering", "--set", "motion.heart_hz=1.6"], "--set motion.heart_hz=1.6: unknown section 'motion'"),
    (["run", "laparoscope_centering", "--set", "camera.fx=-3"],
     "--set camera.fx=-3: expected a finite number > 0 and <= 1e+06, got -3"),
    (["run", "laparoscope_centering", "--set", "gain=3"], "--set gain=3: expected section.key=value"),
    (["run", "laparoscope_centering", "--set", "controller.gain=2", "--set", "camera.rate_hz=33"],
     "--set camera.rate_hz=33: expected a period that is a whole number of run.physics_dt_s"),
    (["run", "laparoscope_centering", "--set", "run.physics_dt_s=0.003"],   # a rule on another key keeps its key
     "--set run.physics_dt_s=0.003: camera.rate_hz: expected a period"),
    (["run", "laparoscope_centering", "--duration", "-1"], "--duration -1: expected a finite number > 0, got -1"),
    (["run", "laparoscope_centering", "--duration", "0.01"], "--duration 0.01: expected more than camera.latency_s"),
    (["run", "laparoscope_centering", "--seed", "-1"], "--seed -1: expected an integer >= 0, got -1"),
    (["snapshot", "laparoscope_centering", "--seed", "-2"], "--seed -2: expected an integer >= 0"),
    (["run", "visp_four_points", "--seed", "1"], "--seed: task 'visp_four_points' ("),
])
def test_an_option_is_blamed_for_its_own_mistake(capsys, args, expected):
    assert main(args + (["--no-record"] if args[0] == "run" else [])) == 2
    message = one_line_error(capsys)
    assert message.startswith(expected), message
    if "closed form" not in message:
        assert ".toml" not in message, message


def test_a_bad_override_found_by_the_simulation_names_its_option_and_leaves_no_recording(capsys, tmp_path,
                                                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "laparoscope_centering", "--set", "robot.q0=[0, 0, 0.5, 0]"]) == 2
    assert one_line_error(capsys).startswith("--set robot.q0=[0, 0, 0.5, 0]: expected values within the joint limits")
    assert list((tmp_path / "recordings").iterdir()) == []


def test_the_files_own_mistake_is_still_the_files(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text((cli.scenario_mod.scenario_dir() / "laparoscope_centering.toml").read_text()
                   .replace("compute_delay_s = ", "compute_delay = "))
    assert main(["run", str(bad), "--set", "camera.fx=500", "--seed", "2", "--no-record"]) == 2
    message = one_line_error(capsys)
    assert message.startswith(f"{bad}: unknown key controller.compute_delay"), message


def test_each_run_records_a_new_file_in_the_current_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert main(["run", "laparoscope_centering", "--duration", "0.1"]) == 1   # too short to pass
    files = sorted((tmp_path / "recordings").iterdir())
    assert len(files) == 2 and all(f.stat().st_size > 0 for f in files)
    assert all(re.fullmatch(r"laparoscope_centering-\d{8}-\d{6}(-\d+)?\.rrd", f.name) for f in files), files
    printed = re.findall(r"^recording: (\S+)", capsys.readouterr().out, re.M)
    assert sorted(tmp_path / p for p in printed) == files


def test_a_new_recording_counts_up_within_a_second(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli.time, "strftime", lambda _: "20250101-120000")
    names = [cli._new_recording("x").name for _ in range(3)]
    assert names == ["x-20250101-120000.rrd", "x-20250101-120000-2.rrd", "x-20250101-120000-3.rrd"]


def test_listing_help_and_user_errors_import_no_simulation():
    """What every call pays: no Rerun, filterpy or scipy before a simulation is made (loading a
    scenario imports the task modules, which register its tables); the tasks themselves load
    Rerun (recorders) and filterpy (predictors) only when used."""
    code = """if True:
        import contextlib, io, sys
        import surgisim.cli, surgisim.scenario
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            for args in (["list"], ["run", "laparoscope_centring"], ["run", "laparoscope_centering", "--set", "camera.fxx=1"],
                         ["snapshot", "laparoscope_centering", "--at", "-1"]):
                surgisim.cli.main(args)
            with contextlib.suppress(SystemExit):
                surgisim.cli.main(["--help"])
        heavy = ("rerun", "filterpy", "scipy")
        print(*[m for m in heavy if m in sys.modules])
        import surgisim.tasks
        print(*[m for m in heavy if m in sys.modules])
    """
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)  # 3 s idle
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:2] == ["", ""], done.stdout


def test_a_snapshot_saves_the_newest_frame_at_or_before_the_time(tmp_path, capsys, make_sim):
    out = tmp_path / "frame.png"
    assert main(["snapshot", "laparoscope_centering", "--at", "0.11", "--output", str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: laparoscope_centering's camera at 0.1 s (320x240)")
    png = cv2.imread(str(out))
    camera = load("laparoscope_centering").camera
    assert png.shape == (camera.height, camera.width, 3)
    assert png.reshape(-1, 3).std(axis=0).min() > 5      # an image, not one colour (nor noise on one)
    sim = make_sim("laparoscope_centering")
    while sim.t <= 0.1 + 1e-9:                            # 50 Hz camera: frames at 0, 0.02, ... 0.1 s
        sim.step()
    assert np.array_equal(png[..., ::-1], sim.acquisition.latest.image)   # the same frame, RGB as BGR


def test_a_closed_form_task_has_no_snapshot(capsys, tmp_path):
    assert main(["snapshot", "discrete_delay", "--output", str(tmp_path / "x.png")]) == 2
    assert "runs in closed form" in one_line_error(capsys)
    assert not (tmp_path / "x.png").exists()


def test_a_run_shorter_than_the_settling_says_so_at_the_start(capsys):
    assert main(["run", "breathing_laparoscope", "--duration", "0.2", "--no-record"]) == 1
    out, err = capsys.readouterr()
    assert re.search(r"^renderer +(tiny|gl)$", out, re.M), out        # a string metric, printed as itself
    settle = settle_s(load("breathing_laparoscope"))   # start + ramp + 3 breaths of its motion
    assert f"note: the run ends at 0.2 s, before the task's settled metrics start ({settle:g} s)" in err, err
    assert settle > 5.0


def test_the_runs_first_line_names_what_set_changed_beside_the_files_description(capsys):
    """The description is the file's ("2-DOF IBVS"); a --set that changes the law says so beside it
    (--seed and --duration are named by their options, not listed)."""
    main(["run", "laparoscope_centering", "--duration", "0.05", "--no-record", "--seed", "3",
          "--set", "controller.dof=4"])
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if x.startswith("laparoscope_centering: "))
    assert "(2-DOF IBVS)" in line and line.endswith("(changed by --set: controller.dof=4)"), line
