"""Uncalibrated reach: no kinematic or camera model, the spot brought to an image goal with a
Jacobian from test moves and Broyden updates (issue: visual servoing toolkit)."""
import numpy as np
import pytest

from surgisim.errors import ScenarioError
from surgisim.scenario import load


def test_reaches_the_goal_from_test_moves(make_sim):
    sim = make_sim("uncalibrated_reach")
    metrics = sim.run()
    assert metrics["initial_error_px"] > 60
    assert metrics["final_error_px"] < 1.0
    assert metrics["jacobian_error_initial"] < 0.05      # the test moves' central differences
    assert metrics["final_stage"] == "done"
    assert metrics["joint_limit_violations"] == 0 and metrics["velocity_limit_violations"] == 0
    # the controller moved only the joints it identified: the others never read more than the
    # encoders' flicker (a count either way) and end where they started (truth)
    q = np.array(sim.history.q)
    flicker = 2 * sim.plant.encoder_resolution[2:] * (1 + 1e-6)
    assert np.all(np.ptp(q[:, 2:], axis=0) <= flicker), np.ptp(q[:, 2:], axis=0)
    np.testing.assert_array_equal(sim.plant.q[2:], sim.scenario.robot.q0[2:])


def test_broyden_converges_from_a_40_percent_wrong_jacobian_and_learns_along_the_way(make_sim):
    sim = make_sim("uncalibrated_reach", "controller.jacobian_px_per_rad=[0.0, -420.0, 420.0, 0.0]")
    metrics = sim.run()
    assert metrics["identification_time_s"] is None and metrics["broyden_updates"] >= 10
    assert metrics["jacobian_error_initial"] > 0.4
    assert metrics["final_error_px"] < 1.0
    assert metrics["jacobian_error_final"] < 0.8 * metrics["jacobian_error_initial"]


def test_a_singular_starting_jacobian_is_a_one_line_error():
    with pytest.raises(ScenarioError, match="controller.jacobian_px_per_rad: expected an invertible"):
        load("uncalibrated_reach", ("controller.jacobian_px_per_rad=[1.0, 2.0, 2.0, 4.0]",))
