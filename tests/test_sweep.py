"""surgisim sweep (surgisim/sweep/): a grid x seeds sweep gives one row per run, each with the
metrics of the matching `surgisim run` (wall time aside), on local processes and on a local Ray;
--resume runs only the missing rows; runs that raise or whose process dies are rows with their
error, and the sweep still writes its summary; a bad --grid is one line before any run.

The sweeps are of laparoscope_centering cut to 0.3 s (0.1 s for the failing laws): the rows'
equality is the point, not the servo's result. Timeouts only guard against a hang."""
import csv
import json
import shutil
import subprocess
import sys
import textwrap

import pytest

from surgisim import cli
from surgisim.errors import ScenarioError
from surgisim.sweep import parse_grid, parse_seeds, sweep
from surgisim.sweep.conditions import split_values
from surgisim.sweep import table
from surgisim.world.gl_renderer import resolve

HANG_S = 600
GAINS, SEEDS, DURATION = ("1", "4"), (0, 1), 0.3
#: Metrics that measure the machine, not the run.
TIMING = {"wall_time_s", "realtime_factor"}


def surgisim(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "surgisim.cli", *args], capture_output=True, text=True,
                          timeout=HANG_S, cwd=cwd)


def same_metrics(row: dict, metrics: dict) -> dict:
    """The metrics where the row and a single run differ, timing aside ({} when equal)."""
    return {k: (row[k], v) for k, v in metrics.items() if k not in TIMING and row[k] != v}


@pytest.fixture(scope="module")
def centering(tmp_path_factory):
    """A 2 gains x 2 seeds sweep from the command line (2 workers), and the metrics of each
    matching `surgisim run --no-record --metrics` (run at the same time, as separate processes)."""
    folder = tmp_path_factory.mktemp("sweep")
    out = folder / "gain"
    sweep_cmd = subprocess.Popen([sys.executable, "-m", "surgisim.cli", "sweep", "laparoscope_centering",
                                  "--seeds", "0:2", "--grid", f"controller.gain={','.join(GAINS)}",
                                  "--duration", str(DURATION), "--workers", "2", "--out", str(out)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = {}
    for gain in GAINS:
        for seed in SEEDS:
            path = folder / f"g{gain}-s{seed}.json"
            runs[gain, seed] = path, subprocess.Popen(
                [sys.executable, "-m", "surgisim.cli", "run", "laparoscope_centering", "--no-record", "--metrics",
                 str(path), "--set", f"controller.gain={gain}", "--seed", str(seed), "--duration", str(DURATION)],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    stdout, stderr = sweep_cmd.communicate(timeout=HANG_S)

    single = {}
    for key, (path, process) in runs.items():
        _, err = process.communicate(timeout=HANG_S)
        assert process.returncode == 1, err        # 0.3 s is too short for [expect]: the criteria fail
        single[key] = json.loads(path.read_text())
    return out, sweep_cmd.returncode, stdout, stderr, single


def test_a_sweep_row_has_the_metrics_of_the_matching_run(centering):
    out, code, stdout, stderr, single = centering
    assert code == 0, stderr       # every run ran; their failed [expect] is the summary's pass rate
    rows = {(r["controller.gain"], r["seed"]): r for r in table.read(out)}
    assert sorted(rows) == sorted(single)
    for (gain, seed), metrics in single.items():
        row = rows[gain, seed]
        assert same_metrics(row, metrics) == {}
        assert row["status"] == "failed" and "final_error_px < 0.5" in row["failed"] and row["error"] == ""
        assert row["wall_s"] > 0 and row["renderer"] == metrics["renderer"] == resolve("auto")   # each worker's own: gl where EGL works
    import pyarrow.parquet as pq

    parquet = pq.read_table(out / "results.parquet").to_pylist()
    assert sorted((r["controller.gain"], r["seed"], r["final_error_px"], r["renderer"]) for r in parquet) == \
        sorted((float(g), s, m["final_error_px"], m["renderer"]) for (g, s), m in single.items())
    summary = (out / "summary.md").read_text()
    assert summary in stdout
    assert "| controller.gain=1 | 2 | 0/2 | 0 |" in summary and "final_error_px median [p10, p90]" in summary
    assert (out / "summary.png").read_bytes().startswith(b"\x89PNG")


def test_resume_runs_only_the_missing_rows(centering, tmp_path):
    out, _, _, _, single = centering
    folder = tmp_path / "gain"
    shutil.copytree(out, folder)
    lines = (folder / "results.csv").read_text().splitlines(keepends=True)
    assert len(lines) == 5
    kept = lines[:3]
    # Killed half-way: two rows finished, the third cut as it was written, the fourth never started.
    (folder / "results.csv").write_text("".join(kept) + lines[3][:-4])
    with pytest.raises(ScenarioError, match="give --resume"):
        sweep("laparoscope_centering", seeds="0:2", grid={"controller.gain": list(GAINS)}, duration=DURATION,
              out=folder)

    rows = sweep("laparoscope_centering", seeds="0:2", grid={"controller.gain": list(GAINS)}, duration=DURATION,
                 out=folder, workers=2, resume=True)

    after = (folder / "results.csv").read_text().splitlines(keepends=True)
    assert after[:3] == kept and len(after) == 5       # the finished rows as they were, two rows added
    ran = {(r[0], int(r[1])) for r in csv.reader(after[3:])}
    done = {(r[0], int(r[1])) for r in csv.reader(kept[1:])}
    assert ran.isdisjoint(done) and ran | done == set(single)
    assert [(r["controller.gain"], r["seed"]) for r in rows] == [(g, s) for g in GAINS for s in SEEDS]
    for row in rows:
        assert same_metrics(row, single[row["controller.gain"], row["seed"]]) == {}


def test_the_local_ray_backend_gives_the_same_rows(centering, tmp_path):
    if not hasattr(pytest.importorskip("ray"), "remote"):     # a folder named ray (Ray's /tmp/ray), not Ray
        pytest.skip("Ray is not installed")
    *_, single = centering
    rows = sweep("laparoscope_centering", seeds="0:2", grid={"controller.gain": list(GAINS)}, duration=DURATION,
                 out=tmp_path / "ray", workers=2, ray="local")
    assert len(rows) == 4
    for row in rows:
        assert row["status"] == "failed" and same_metrics(row, single[row["controller.gain"], row["seed"]]) == {}


FAULTY_LAWS = textwrap.dedent("""
    import os, signal
    from surgisim.control.ibvs import PointIBVS

    class Raises(PointIBVS):
        def command(self, t, measurement, encoders):
            raise RuntimeError(f"boom at t={t:.2f}")

    class Crashes(PointIBVS):
        def command(self, t, measurement, encoders):
            os.kill(os.getpid(), signal.SIGSEGV)
""")


def test_runs_that_raise_or_die_are_rows_with_their_error(tmp_path):
    """A law that raises and one whose process segfaults (both load fine: the error comes at run
    time), next to a law that runs: every run is a row, the summary is written, the exit is 1."""
    (tmp_path / "faulty_laws.py").write_text(FAULTY_LAWS)
    laws = "'surgisim.control.ibvs:PointIBVS','faulty_laws:Raises','faulty_laws:Crashes'"
    done = surgisim("sweep", "laparoscope_centering", "--grid", f"controller.law={laws}", "--duration", "0.1",
                    "--workers", "2", "--out", "out", cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "2 of 3 run(s) ended in an error" in done.stderr, (tmp_path / "out" / "results.csv").read_text()
    with (tmp_path / "out" / "results.csv").open(newline="") as f:
        rows = {r["controller.law"]: r for r in csv.DictReader(f)}
    assert rows["'surgisim.control.ibvs:PointIBVS'"]["status"] == "failed"
    assert rows["'surgisim.control.ibvs:PointIBVS'"]["initial_error_px"] != ""
    assert rows["'faulty_laws:Raises'"]["status"] == "error"
    assert rows["'faulty_laws:Raises'"]["error"] == ("the controller faulty_laws:Raises raised at t = 0 s: "
                                                     "RuntimeError: boom at t=0.00")
    assert rows["'faulty_laws:Crashes'"]["error"] == "the run's process died (signal SIGSEGV)"
    assert rows["'faulty_laws:Crashes'"]["final_error_px"] == ""
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| controller.law='faulty_laws:Raises' | 1 | 0/1 | 1 |" in summary
    assert "the run's process died (signal SIGSEGV) (1)" in summary and summary in done.stdout


@pytest.mark.parametrize("grid, message", [
    ("controller.gian=1,2", "--grid controller.gian=1: unknown key controller.gian (did you mean 'gain'?)"),
    ("controller.gain=1,fast", "--grid controller.gain=fast: expected a finite number >= 0, got 'fast'"),
    ("controller.gain=1,[2", "--grid controller.gain=1,[2: expected TOML values separated by commas"),
    ("gain=1,2", "--grid gain=1,2: expected section.key=VALUE,VALUE,..."),
])
def test_a_bad_grid_is_one_line_before_any_run(tmp_path, capsys, grid, message):
    out = tmp_path / "out"
    assert cli.main(["sweep", "laparoscope_centering", "--grid", grid, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"surgisim: error: {message}") and err.count("\n") == 1, err
    assert not out.exists()


def test_grid_values_split_at_top_level_commas():
    assert split_values("1, 2.5,4") == ["1", "2.5", "4"]
    assert split_values("[0,0,0.07,0],[0.1,0,0.07,0]") == ["[0,0,0.07,0]", "[0.1,0,0.07,0]"]
    assert split_values("'a,b', \"c\\\",d\", {x = 1, y = 2}") == ["'a,b'", '"c\\",d"', "{x = 1, y = 2}"]
    assert parse_grid("robot.q0=[0,0,0.07,0],[0.1,0,0.07,0]") == ("robot.q0", ("[0,0,0.07,0]", "[0.1,0,0.07,0]"))
    with pytest.raises(ScenarioError, match="2 twice"):
        parse_grid("controller.gain=2,2")


def test_seeds():
    assert parse_seeds("0:3") == (0, 1, 2)
    assert parse_seeds("0:2,7") == (0, 1, 7)
    for bad in ("3:3", "a", "-1", "0:2,1"):
        with pytest.raises(ScenarioError, match="--seeds"):
            parse_seeds(bad)


def test_a_user_error_imports_neither_the_table_nor_the_plots_nor_ray(tmp_path):
    """pyarrow, matplotlib and Ray load when a sweep runs, not for an answer that comes at once."""
    code = f"""if True:
        import contextlib, io, sys
        import surgisim.cli
        with contextlib.redirect_stderr(io.StringIO()):
            assert surgisim.cli.main(["sweep", "laparoscope_centering", "--grid", "controller.gain=1,x",
                                      "--ray", "--out", {str(tmp_path / "out")!r}]) == 2
        print(*[m for m in ("pyarrow", "matplotlib", "ray") if m in sys.modules])
    """
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG_S)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "\n", done.stdout


def test_without_ray_installed_ray_is_one_line_telling_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)       # import ray raises ImportError
    out = tmp_path / "out"
    assert cli.main(["sweep", "laparoscope_centering", "--ray", "--duration", "0.1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == "surgisim: error: --ray: Ray is not installed here: pip install 'surgisim[ray]'\n"
    assert not out.exists()
