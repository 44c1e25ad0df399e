"""Runs that end early keep what they did: a signal ends `surgisim run` and `surgisim sweep` at a
step with the metrics so far, a killed run's recording holds all but its last second, and a part
that raises is named with the user's own traceback. Waits on the processes are hang guards only."""
import json
import os
import re
import signal
import subprocess
import sys
import time
import warnings

import pytest
import rerun.chunk as rc

from conftest import entity_rows
from surgisim.cli import main
from surgisim.scenario import load
from surgisim.sweep.table import Table

SURGISIM = [sys.executable, "-m", "surgisim.cli"]
HANG_S = 900          # a guard only: these runs take seconds


def _sim_times(path, entity: str | None = None) -> list[float]:
    """Every sim_time (s) logged in a recording (on one entity path, if given)."""
    times = []
    for chunk in rc.RrdReader(str(path)).stream().to_chunks():
        if entity is not None and chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if "sim_time" in batch.schema.names:
            times += [t.total_seconds() for t in batch.column("sim_time").to_pylist() if t is not None]
    return times


def _progress_until(process, fraction: float) -> float:
    """Read the run's progress bar as it prints until it shows `fraction` done; the fraction shown.
    The run ending first (its output closed) fails the test."""
    text, seen = "", 0.0
    while seen < fraction:
        chunk = os.read(process.stderr.fileno(), 4096).decode()
        assert chunk and process.poll() is None, text
        text += chunk
        seen = max([seen] + [float(m.group(1)) / 100 for m in re.finditer(r"(\d+\.\d)%", text[-200:])])
    return seen


def _started(args, tmp_path):
    return subprocess.Popen(SURGISIM + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_the_run_at_a_step_with_its_metrics_and_recording(tmp_path, signum, status):
    record, metrics = tmp_path / "r.rrd", tmp_path / "m.json"
    run = _started(["run", "laparoscope_centering", "--duration", "20", "--progress", "--record", str(record),
                    "--metrics", str(metrics)], tmp_path)
    _progress_until(run, 0.1)           # 2 simulated seconds in
    run.send_signal(signum)
    out, err = run.communicate(timeout=HANG_S)
    err = err.decode()
    assert run.returncode == status, err
    assert "Traceback" not in err and f"interrupted by {signal.Signals(signum).name}" in err
    written = json.loads(metrics.read_text())
    assert written["interrupted"] == signal.Signals(signum).name
    assert 2.0 <= written["sim_time_s"] < 20.0
    assert written["frames"] >= 2.0 * 50 - 5          # 50 Hz camera: the frames up to the stop
    assert written["final_error_px"] < written["initial_error_px"]   # metrics of the run so far, not empty
    assert "final_error_px" in out.decode()
    with warnings.catch_warnings():
        warnings.simplefilter("error")        # closed properly: a footer, no legacy-format warning
        last = max(_sim_times(record))
    assert written["sim_time_s"] - 0.1 <= last <= written["sim_time_s"]


def test_a_killed_run_keeps_all_but_its_last_second_of_recording(tmp_path):
    record = tmp_path / "r.rrd"
    run = _started(["run", "laparoscope_centering", "--duration", "60", "--progress", "--record", str(record)],
                   tmp_path)
    shown = _progress_until(run, 0.1)         # 6 simulated seconds
    run.kill()
    run.communicate(timeout=HANG_S)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # a killed file has no footer: read by scanning it
        last = max(_sim_times(record))
        joints_last = max(_sim_times(record, "/plots/joints/q"))
        rows = entity_rows(record)
    # Without the flush every second the file held only its static rows (last 0 s); with it, all
    # but the last second of wall time: at least half of what the progress bar had shown.
    assert last >= 0.5 * 60.0 * shown, (last, 60.0 * shown)
    # every control step's row up to the joints' last one written (the kill can come while a flush
    # writes, the joints' chunk after the images' of later times: the file's last time over all
    # entities is not the joints')
    assert joints_last >= 0.5 * 60.0 * shown, (joints_last, 60.0 * shown)
    assert rows["/plots/joints/q"] >= 50 * (joints_last - 0.1)


BOOM = '''
class Boom:
    """A law with a bug: it divides by zero once past 0.5 s."""

    def __init__(self, params, context):
        pass

    def command(self, t, measurement, encoders):
        if t > 0.5:
            return self.steer(measurement)
        return None

    def steer(self, measurement):
        return 1 / 0
'''


def test_a_part_that_raises_is_named_with_the_users_traceback(tmp_path, capsys, monkeypatch):
    (tmp_path / "mylab.py").write_text(BOOM)
    monkeypatch.syspath_prepend(str(tmp_path))
    record, metrics = tmp_path / "r.rrd", tmp_path / "m.json"
    code = main(["run", "laparoscope_centering", "--duration", "3", "--set", 'controller.law="mylab:Boom"',
                 "--record", str(record), "--metrics", str(metrics)])
    err = capsys.readouterr().err
    assert code == 1
    assert "the controller mylab:Boom raised at t = 0.52 s" in err
    assert err.strip().endswith("the run stopped there: the metrics so far above, the recording kept")
    trace = err[err.index("Traceback"):]
    assert 'mylab.py", line 10, in command' in trace and 'mylab.py", line 14, in steer' in trace
    assert "return 1 / 0" in trace and "ZeroDivisionError" in trace
    assert "runner.py" not in trace and "cli.py" not in trace      # the user's lines, not ours
    written = json.loads(metrics.read_text())
    assert written["failed_part"] == "controller mylab:Boom"
    assert written["sim_time_s"] == pytest.approx(0.52) and written["frames"] == 26
    assert max(_sim_times(record)) >= 0.5                          # the recording up to the failure


def test_a_command_of_the_wrong_length_is_one_line_naming_the_law(tmp_path, capsys, monkeypatch):
    """A law returning three joint rates to the 4-input holder: the run stops at its first command,
    one line says what it returned and what the plant takes, no traceback; metrics kept."""
    (tmp_path / "mylab_short.py").write_text("import numpy as np\n\nclass Three:\n"
                                             "    def __init__(self, params, context):\n        pass\n\n"
                                             "    def command(self, t, measurement, encoders):\n"
                                             "        return np.zeros(3)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    metrics = tmp_path / "m.json"
    code = main(["run", "laparoscope_centering", "--duration", "1", "--no-record", "--metrics", str(metrics),
                 "--set", 'controller.law="mylab_short:Three"'])
    err = capsys.readouterr().err
    assert code == 1
    assert "Traceback" not in err
    assert ("the controller mylab_short:Three returned a command of shape (3,): expected None or 4 numbers, the "
            "inputs of its plant (FulcrumPlant) (at t = 0 s)") in err
    assert err.strip().endswith("the run stopped there: the metrics so far above")   # --no-record: none kept
    assert json.loads(metrics.read_text())["failed_part"] == "controller mylab_short:Three"


def test_a_part_that_cannot_be_built_is_named_with_the_users_traceback(tmp_path, capsys, monkeypatch):
    (tmp_path / "mylab_build.py").write_text("class NoArgs:\n    def command(self, t, measurement, encoders):\n        pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["run", "laparoscope_centering", "--no-record", "--set", 'controller.law="mylab_build:NoArgs"']) == 1
    err = capsys.readouterr().err
    assert "TypeError: NoArgs() takes no arguments" in err
    assert err.strip().endswith("surgisim: error: the controller mylab_build:NoArgs raised as it was built (its traceback "
                                "above): no run")


class FailingObserver:
    def state(self, sim):
        if sim.t > 0.2:
            raise RuntimeError("my observer's bug")


def test_an_observer_that_raises_stops_the_run_and_is_named(make_sim):
    from surgisim.interrupt import PartFailure

    sim = make_sim()
    sim.attach(FailingObserver())
    with pytest.raises(PartFailure) as info:
        sim.run(duration=1.0)
    failure = info.value
    assert failure.part == "observer test_interrupt:FailingObserver"
    assert isinstance(failure.__cause__, RuntimeError)
    assert failure.metrics["sim_time_s"] == pytest.approx(0.202)   # the first control step past 0.2 s (its end)


def test_a_signal_ends_a_sweep_with_its_runs_in_flight_marked_interrupted(tmp_path):
    out = tmp_path / "sweep"
    sweep = subprocess.Popen(SURGISIM + ["sweep", "laparoscope_centering", "--seeds", "0:3", "--workers", "2",
                                         "--duration", "200", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    # The workers into their runs (200 s simulated each): 8 s of CPU each is past the imports and
    # the world's building (about 3 s), far from a run's end.
    while len(workers := _workers(sweep.pid)) < 2 or min(map(_cpu_s, workers)) < 8.0:
        assert sweep.poll() is None
        time.sleep(0.2)
    os.killpg(sweep.pid, signal.SIGINT)             # Ctrl-C in a terminal reaches the whole group
    _, err = sweep.communicate(timeout=HANG_S)
    assert sweep.returncode == 130, err.decode()
    assert b"Traceback" not in err
    rows = (out / "results.csv").read_text().splitlines()[1:]
    assert len(rows) == 2 and all(",interrupted," in r for r in rows), rows   # the third never started
    assert all(re.search(r"interrupted by SIGINT at t = [\d.]+ s", r) for r in rows), rows
    resumed = Table(out, [], list(load("laparoscope_centering").metrics), json.loads((out / "sweep.json").read_text()),
                    resume=True)
    resumed.close()
    assert resumed.rows == {}                        # --resume runs them again


def _cpu_s(pid: str) -> float:
    """The CPU time (s, user and system) a process has used so far."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:                # gone: the sweep's poll says why
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _workers(pid: int) -> list[str]:
    """The sweep's worker processes (spawned multiprocessing children)."""
    found = []
    for child in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{child}/stat") as f:
                parent = int(f.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{child}/cmdline", "rb") as f:
                spawned = b"spawn_main" in f.read()
        except (OSError, ValueError):
            continue
        if parent == pid and spawned:
            found.append(child)
    return found
