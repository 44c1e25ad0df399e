import collections
import json
import subprocess
import sys

import numpy as np
import pytest
import rerun.chunk as rc

from surgisim.errors import ScenarioError
from surgisim.scenario import load
from surgisim.tasks import make_simulation


@pytest.fixture
def make_sim():
    """Build a Simulation of a scenario with overrides; closes it after the test."""
    sims = []

    def build(name="laparoscope_centering", *overrides, recorder=None):
        sim = make_simulation(load(name, tuple(overrides)), recorder=recorder)
        sims.append(sim)
        return sim

    yield build
    for sim in sims:
        sim.close()


def run_metrics(scenario: str, *overrides) -> dict:
    """The metrics of a whole run of the scenario with --set overrides (the simulation closed)."""
    sim = make_simulation(load(scenario, overrides))
    try:
        return sim.run()
    finally:
        sim.close()


def load_error(scenario: str, override: str) -> str:
    """The message of the ScenarioError that loading the scenario with one --set override raises,
    checked to be one line naming the scenario's file."""
    with pytest.raises(ScenarioError) as info:
        load(scenario, (override,))
    message = str(info.value)
    assert "\n" not in message and f"{scenario}.toml" in message
    return message


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angles (rad) of matrices R (..., 3, 3), accurate for small ones (the skew part
    against the trace: arccos of the trace alone loses ~1e-8 near 0)."""
    R = np.asarray(R)
    vee = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1)
    return np.arctan2(np.linalg.norm(vee, axis=-1) / 2, (np.trace(R, axis1=-2, axis2=-1) - 1) / 2)


def true_error(sim) -> np.ndarray:
    """|true spot pixel - desired| per processed frame (ground truth, for assertions)."""
    return np.linalg.norm(np.array(sim.true_px) - sim.desired_px, axis=1)


def entity_rows(path) -> collections.Counter:
    """Rows logged per entity path in a Rerun recording file."""
    rows = collections.Counter()
    for chunk in rc.RrdReader(str(path)).stream().to_chunks():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def record_briefly(make_sim, scenario: str, path, seconds: float):
    """Run a scenario for `seconds` with its recorder writing `path`; returns the simulation."""
    from surgisim.tasks import make_recorder

    recorder = make_recorder(load(scenario), path)
    sim = make_sim(scenario, recorder=recorder)
    sim.run(seconds)
    recorder.close()
    return sim


def cli_metrics(scenario: str, folder, timeout_s: float) -> dict:
    """`surgisim run SCENARIO --no-record --metrics` from the command line: its metrics (the run
    must exit 0, its [expect] holding)."""
    out = folder / "m.json"
    done = subprocess.run([sys.executable, "-m", "surgisim.cli", "run", scenario, "--no-record", "--metrics", str(out)],
                          capture_output=True, text=True, timeout=timeout_s)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(out.read_text())


#: Test files whose runs take minutes, started first so that parallel workers (make test runs
#: pytest-xdist, a file per worker) finish together instead of one waiting on the longest.
LONGEST_FIRST = ("test_heart.py", "test_breathing.py", "test_krupa.py", "test_alignment.py")


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))   # stable: the rest keep their order
