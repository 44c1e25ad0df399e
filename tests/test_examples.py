"""The examples a new user starts from: a law of one's own (from Python and named from TOML, the
same metrics), a metric of one's own (an observer), a scene built in Python."""
import importlib
import sys

import pytest

import surgisim
from surgisim import ROOT
from surgisim.errors import ScenarioError
from surgisim.scenario import load

EXAMPLES = ROOT / "examples"


@pytest.fixture
def examples(monkeypatch):
    """The examples folder as a user's current folder (its modules found there)."""
    monkeypatch.chdir(EXAMPLES)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    yield lambda name: importlib.import_module(name)
    for name in ("my_controller", "my_metric", "scene_in_python"):
        sys.modules.pop(name, None)


def run(sim) -> dict:
    try:
        return sim.run()
    finally:
        sim.close()


def test_my_law_meets_the_centering_criteria_from_python_and_from_toml_alike(examples):
    law = examples("my_controller").ProportionalLaw
    sim = surgisim.simulation("laparoscope_centering")
    sim.controller = law(law.Params(), sim.context)
    swapped = run(sim)
    assert all(c.holds(swapped) for c in sim.scenario.expect), swapped
    named = load("laparoscope_centering", ("controller.law=my_controller:ProportionalLaw",
                                           'run.observers=["my_metric:TimeNearGoal"]'))
    from_toml = run(surgisim.simulation(named))
    assert {k: v for k, v in from_toml.items() if k not in ("wall_time_s", "realtime_factor", "time_near_goal_s")} \
        == {k: v for k, v in swapped.items() if k not in ("wall_time_s", "realtime_factor")}
    # the user's metric: within 2 px from before the 1 px settling time to the end, after the approach
    near, duration = from_toml["time_near_goal_s"], named.run.duration_s
    assert duration - from_toml["settling_time_s"] <= near <= duration - 0.5


def test_a_users_law_and_observer_are_one_line_errors_when_wrong(examples, tmp_path, monkeypatch):
    (tmp_path / "bad_law.py").write_text("class NoCommand:\n    pass\n")
    monkeypatch.chdir(tmp_path)   # a user's module in the current folder
    for override, expected in (("controller.law=my_controller:Nope", "controller.law: expected a class 'Nope'"),
                               ("controller.law=bad_law:NoCommand", "controller.law: expected a class with a command("),
                               ("controller.law=nowhere:Law", "controller.law: no module 'nowhere' (from 'nowhere:Law') "
                                                              f"on the path, in {ROOT / 'scenarios'} or {tmp_path}"),
                               ("controller.law=my_controller", 'controller.law: expected "package.module:Class"'),
                               ("controller.gainn=3", "unknown key controller.gainn"),
                               ('run.observers=["my_metric:Missing"]', "run.observers: expected a class 'Missing'")):
        with pytest.raises(ScenarioError) as info:
            load("laparoscope_centering", (override,))
        assert expected in str(info.value) and "\n" not in str(info.value), (override, str(info.value))


def test_the_scene_built_in_python_meets_its_own_criteria(examples):
    scenario = examples("scene_in_python").scenario
    assert scenario.controller.dof == 4 and len(scenario.phantom.highlights) == 3
    metrics = run(surgisim.simulation(scenario))
    assert all(c.holds(metrics) for c in scenario.expect), metrics
    assert metrics["initial_error_px"] > 100   # the scripted aim starts the spot far off the goal (132.7 px)
