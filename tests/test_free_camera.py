"""The same math as ViSP's boost-your-servo tutorial gives the same iteration counts:
191 with lambda = 0.5, 91 with the adaptive gain (4, 0.4, 30) (tutorial-boost-vs); seed 004's
discrete-time loop with a delay has the analytic stability limit and response."""
import numpy as np
import pinocchio as pin
import pytest

from surgisim.control.free_camera import servo_points
from surgisim.control.gains import AdaptiveGain, ConstantGain
from surgisim.errors import ScenarioError
from surgisim.scenario import load
from surgisim.tasks import make_simulation

SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
cdMo = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.75]))
# ViSP's vpHomogeneousMatrix(tx, ty, tz, tux, tuy, tuz): translation and theta-u.
cMo = pin.SE3(pin.exp3(np.radians([10.0, -10.0, 50.0])), np.array([0.15, -0.1, 1.0]))


@pytest.mark.parametrize("gain, visp_iterations", [(ConstantGain(0.5), 191), (AdaptiveGain(4.0, 0.4, 30.0), 91)])
def test_iteration_counts_match_visp(gain, visp_iterations):
    result = servo_points(SQUARE, cMo, cdMo, gain)
    assert result.iterations is not None and abs(result.iterations - visp_iterations) <= 3, result.iterations


def test_constant_gain_decays_the_error_exponentially():
    """e_{k+1} = (1 - lambda dt) e_k to first order: the measured per-step ratio of |e|."""
    result = servo_points(SQUARE, cMo, cdMo, ConstantGain(0.5))
    norms = np.linalg.norm(result.errors, axis=1)
    ratio = np.exp(np.polyfit(np.arange(len(norms))[50:], np.log(norms[50:]), 1)[0])
    assert ratio == pytest.approx(1 - 0.5 * 0.04, abs=2e-3)


def test_visp_four_points_scenario_reports_visp_counts_and_a_faster_schedule_at_the_same_speeds():
    metrics = make_simulation(load("visp_four_points")).run()
    assert abs(metrics["iterations_constant"] - 191) <= 3 and abs(metrics["iterations_adaptive"] - 91) <= 3
    assert metrics["iterations_best"] < metrics["iterations_adaptive"]
    assert metrics["best_peak_speed_mps"] <= metrics["peak_speed_mps"] * (1 + 1e-9)
    assert metrics["best_peak_rate_radps"] <= metrics["peak_rate_radps"] * (1 + 1e-9)


def scalar_delay_response(k: float, d: int, n: int) -> np.ndarray:
    """e[m+1] = e[m] - k e[m-d] from e = 1 (commands before the start are zero)."""
    e = [1.0] * (d + 1)
    for m in range(d, n + d):
        e.append(e[m] - k * e[m - d])
    return np.array(e[:n])


@pytest.mark.parametrize("delay, limit", [(1, 1.0), (2, 2 * np.sin(np.pi / 10))])
def test_discrete_delay_stability_limit_and_response(delay, limit):
    metrics = make_simulation(load("discrete_delay", (f"loop.delay_frames={delay}",))).run()
    assert metrics["stability_limit_analytic"] == pytest.approx(limit)
    assert metrics["stability_limit_error"] < 0.05
    assert metrics["pole_radius"] == pytest.approx(metrics["pole_radius_analytic"], rel=0.02)
    # the measured overshoot is the linear recursion's
    e = scalar_delay_response(0.34, delay, 60)
    assert metrics["overshoot_ratio"] == pytest.approx(max(0.0, -e.min()), abs=0.01)


def test_discrete_delay_gain_just_past_the_limit_diverges():
    task = make_simulation(load("discrete_delay"))
    assert task.growth_rate(0.95) < 0 < task.growth_rate(1.05)


@pytest.mark.parametrize("override, message", [
    ("target.points_m=[[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]", "target.points_m: expected at least 3 points"),
    ("start.xyz_m=[0.0, 0.0, -0.5]", "start.xyz_m: expected a pose with every target point in front"),
    ("servo.best_gain_max=[30.0]", "servo.best_gain_max: expected gains <= 1 / servo.period_s"),
])
def test_free_camera_scenario_errors_name_the_key(override, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(")):
        load("visp_four_points", (override,))


@pytest.mark.parametrize("focal_error, max_looks", [(0.0, 1), (0.05, 6)])
def test_look_then_move_lands_in_one_look_when_calibrated_and_converges_when_not(focal_error, max_looks):
    """Static look-then-move with solvePnP poses: exact calibration lands the first
    move; a 5% focal-length error leaves a residual that each look shrinks."""
    from surgisim.camera.model import Intrinsics
    from surgisim.control.free_camera import look_then_move
    from surgisim.vision.pose import solve_pnp

    K = Intrinsics(800.0, 800.0, 320.0, 240.0, 640, 480)
    believed = Intrinsics(800.0 * (1 + focal_error), 800.0 * (1 + focal_error), 320.0, 240.0, 640, 480)
    result = look_then_move(SQUARE, cMo, cdMo, K, believed, solve_pnp, tolerance_px=0.1)
    assert result.looks is not None and result.looks <= max_looks, result.errors_px
    assert np.all(np.diff(result.errors_px) < 0)  # every look gets closer


@pytest.mark.parametrize("interaction, inverse", [("current", "pinv"), ("desired", "pinv"), ("mean", "pinv"),
                                                  ("current", "transpose")])
def test_every_interaction_choice_converges_from_the_visp_start(interaction, inverse):
    """L at the current, desired or mean points, pseudo-inverse or transpose: all reach the goal
    (the transpose law decays each mode at its own rate lambda sigma_i^2, so its gain is scaled)."""
    gain = ConstantGain(0.5 if inverse == "pinv" else 0.5 / 0.5 ** 2)
    result = servo_points(SQUARE, cMo, cdMo, gain, interaction=interaction, inverse=inverse, max_iterations=3000)
    assert result.iterations is not None, (interaction, inverse)
    assert np.linalg.norm(result.errors[-1]) ** 2 < 1e-4


def test_smooth_start_begins_at_rest_and_still_converges():
    from surgisim.control.law import SmoothStart

    plain = servo_points(SQUARE, cMo, cdMo, ConstantGain(0.5))
    smooth = servo_points(SQUARE, cMo, cdMo, ConstantGain(0.5), smooth_start=SmoothStart(mu=4.0))
    assert np.abs(smooth.velocities[0]).max() == 0.0 < np.abs(plain.velocities[0]).max()
    assert smooth.iterations is not None and abs(smooth.iterations - plain.iterations) < 0.1 * plain.iterations


# ViSP 3.5 parity (DESIGN.md): from the goal turned by 180 degrees about the optical axis, at 0.75 m.
HALF_TURN = pin.SE3(pin.exp3(np.array([0.0, 0.0, np.pi])), np.zeros(3)) * cdMo
# The same, tilted by 1e-13 rad: L mean's escape from the symmetric start then starts from this
# tilt, not from the machine's rounding (measured here: rounding alone 267 / 167 iterations,
# tilts of 1e-15, 1e-13, 1e-11, 1e-9 rad 265, 260, 254, 250 / 167, 165, 165, 165).
TILTED_HALF_TURN = pin.SE3(pin.exp3(np.array([0.0, 1e-13, np.pi])), np.zeros(3)) * cdMo
VISP_CAMERA = {"max_speed": 1.0, "max_rate": np.radians(90.0)}  # vpSimulatorCamera's saturation


def test_saturate_twist_scales_the_whole_twist_and_keeps_its_direction():
    from surgisim.control.law import saturate_twist

    v = np.array([2.0, -0.5, 0.1, 0.0, np.radians(180.0), 0.2])
    out = saturate_twist(v, 1.0, np.radians(90.0))
    assert np.allclose(out, 0.5 * v)  # both limits exceeded 2x: the smaller factor, 0.5
    assert np.array_equal(saturate_twist(v), v) and np.array_equal(saturate_twist(0.1 * v, 1.0, 1.0), 0.1 * v)


@pytest.mark.parametrize("gain, visp_iterations", [(ConstantGain(0.5), 264), (AdaptiveGain(4.0, 0.4, 30.0), 167)])
def test_half_turn_with_L_mean_converges_with_visp_cutoff_and_saturation(gain, visp_iterations):
    """L mean at 180 degrees has two exactly null singular values (vz and wz cancel between the
    current and desired points); numpy's default pinv inverts their rounding noise (1e-16) into a
    1e13 m/s command (here the tilt's, 1e-13). ViSP's 1e-6 cut-off drops them; the camera leaves the symmetric start as
    rounding breaks it, and vpSimulatorCamera's saturation bounds the escape (without it the
    cut-off alone still runs away, to 1e4 m/s). Started tilted by 1e-13 rad so that the count does
    not hang on the machine's rounding (ViSP's own 264 did, on its machine)."""
    wild = servo_points(SQUARE, TILTED_HALF_TURN, cdMo, gain, interaction="mean", rcond=None, max_iterations=400)
    assert wild.iterations is None and np.abs(wild.velocities).max() > 1e9
    result = servo_points(SQUARE, TILTED_HALF_TURN, cdMo, gain, interaction="mean", rcond=1e-6, max_iterations=2000,
                          **VISP_CAMERA)
    assert result.iterations is not None and abs(result.iterations - visp_iterations) <= 5, result.iterations
    assert np.abs(result.velocities[:, :3]).max() <= 1.0 + 1e-12
    assert np.abs(result.velocities[:, 3:]).max() <= np.radians(90.0) + 1e-12


def test_half_turn_with_L_current_retreats_at_the_saturated_speed_as_visp():
    """L current at 180 degrees sees only a scale error: the camera backs away along its axis, the
    points shrink to the centre and the error norm |s - s*| tends to |s*| = 0.3771 from above.
    vpSimulatorCamera caps the retreat at 1 m/s: after 5000 iterations (200 s) ViSP is at 201 m
    with the error levelled off at 0.3785 (the norm, not the sum of squares: that is 0.1433)."""
    result = servo_points(SQUARE, HALF_TURN, cdMo, ConstantGain(0.5), max_iterations=5001, **VISP_CAMERA)
    norms = np.linalg.norm(result.errors, axis=1)
    assert result.iterations is None
    assert abs(result.cMo[5000].translation[2] - 201.0) < 1.0
    assert abs(norms[5000] - 0.3785) < 1e-3, norms[5000]
    assert 0 < norms[4000] - norms[5000] < 1e-3  # levelled off, still decreasing
    assert np.allclose(result.velocities[1000:, 2], -1.0)  # the retreat at the speed limit


@pytest.mark.parametrize("form", ["initial", "visp"])
def test_continuous_gain_matches_visp_in_both_forms(form):
    """ViSP's continuous gain (adaptive 4, 0.4, 30 with mu 4): 98 / 108 / 103 iterations for L
    current / desired / mean; surgisim's form (the initial command at the initial gain) and
    vpServo's (the initial term at the current gain) give the same counts, trajectories apart."""
    from surgisim.control.law import SmoothStart

    counts = [servo_points(SQUARE, cMo, cdMo, AdaptiveGain(4.0, 0.4, 30.0), interaction=at,
                           smooth_start=SmoothStart(4.0, form)).iterations for at in ("current", "desired", "mean")]
    assert counts == [98, 108, 103]


def test_visp_options_through_the_scenario():
    """The [servo] keys: the shipped scenario keeps ViSP's 191 / 91 with the 1e-6 cut-off; the
    half turn with L mean and ViSP's camera limits; the continuous gain in ViSP's form."""
    half_turn = ("start.xyz_m=[0.0, 0.0, 0.75]", "start.thetau_deg=[0.0, 6e-12, 180.0]", 'servo.interaction="mean"',
                 "servo.max_speed_mps=1.0", "servo.max_rate_degps=90.0")
    metrics = make_simulation(load("visp_four_points", half_turn)).run()
    assert abs(metrics["iterations_constant"] - 264) <= 5 and abs(metrics["iterations_adaptive"] - 167) <= 5, metrics
    smooth = ("servo.smooth_start_mu=4.0", 'servo.smooth_start_form="visp"')
    assert make_simulation(load("visp_four_points", smooth)).run()["iterations_adaptive"] == 98


@pytest.mark.parametrize("override, message", [
    ("servo.pinv_rcond=2.0", "servo.pinv_rcond: expected a finite number >= 0 and <= 1"),
    ("servo.max_speed_mps=-1.0", "servo.max_speed_mps: expected a finite number >= 0"),
    ('servo.smooth_start_form="vpServo"', "servo.smooth_start_form: expected one of 'initial', 'visp'"),
    ('servo.interaction="both"', "servo.interaction: expected one of 'current', 'desired', 'mean'"),
])
def test_visp_option_errors_name_the_file_and_key(override, message):
    with pytest.raises(ScenarioError, match=r"visp_four_points\.toml: " + message):
        load("visp_four_points", (override,))
