"""Faults injected into the centering loop ([faults], surgisim/faults.py): the loop keeps running,
the holder stays within its limits with finite commands, holds still while blind (moving only as
the commands already in flight take it), and the spot is back within the task's bound (0.5 px)
within 2 s of the fault's end and stays there over the run's last 0.4 s at least (measured: back
0.9-1.4 s after the blind, stalled and dark spells, within 0.09 px after). The centering run
settles at about 1.7 s from 108 px."""
import numpy as np
import pytest

from conftest import entity_rows
from surgisim.faults import FaultInjector
from surgisim.scenario import load
from surgisim.sections import Faults
from surgisim.tasks import make_simulation

BOUND_PX = 0.5          # the task's [expect] on the final error
RECOVERY_S = 2.0        # the time the spot is allowed to come back within it after a fault
RECOVERED_FRAMES = 20   # frames after it that must all be within the bound (0.4 s at 50 Hz)


def _run(duration: float, *faults: str, recorder=None) -> tuple:
    """(metrics, sim, control-step times, joints at them, true error per frame, frame times). The
    encoders without their reading noise: a joint held still reads still."""
    sim = make_simulation(load("laparoscope_centering", (*faults, f"run.duration_s={duration}", "robot.encoder_noise_counts=0")),
                          recorder=recorder)
    try:
        metrics = sim.run()
    finally:
        sim.close()
    q = np.array(sim.history.q)
    t_q = np.arange(len(q)) * sim.control_every * sim.dt + sim.dt     # each control step's end
    error = np.linalg.norm(np.array(sim.true_px) - sim.desired_px, axis=1)
    return metrics, sim, t_q, q, error, np.array(sim.history.frame_t)


def _safe(metrics: dict, sim, q: np.ndarray) -> None:
    """Within the joint limits, finite, no command refused for a NaN."""
    holder = sim.plant.holder
    assert np.all(np.isfinite(q))
    assert np.all(q >= holder.lower - 1e-12) and np.all(q <= holder.upper + 1e-12)
    assert metrics["rejected_commands"] == 0
    assert metrics["joint_limit_violations"] == 0 and metrics["velocity_limit_violations"] == 0


def _moved(t_q, q, t0: float, t1: float) -> float:
    """The largest joint displacement between control steps in [t0, t1]."""
    inside = q[(t_q >= t0) & (t_q <= t1)]
    return float(np.abs(inside - inside[0]).max())


def _recovered(error, t_frames, after_s: float) -> bool:
    """Within BOUND_PX on every frame from RECOVERY_S after the fault's end (after_s) to the run's
    end, which holds RECOVERED_FRAMES at least."""
    late = t_frames >= after_s + RECOVERY_S
    assert late.sum() >= RECOVERED_FRAMES, f"the run ends {late.sum()} frames after the recovery time"
    return bool(np.all(error[late] < BOUND_PX))


def test_blind_the_loop_holds_still_once_the_commands_in_flight_are_spent():
    """Every frame exposed in [0.6, 1.1) s is lost, during the approach (the spot 30-60 px away)."""
    metrics, sim, t_q, q, error, t_f = _run(3.6, "faults.drop_at=[[0.6, 0.5]]")
    _safe(metrics, sim, q)
    assert metrics["dropped_frames"] == 25 and metrics["blind_holds"] >= 15
    # Blind from the first missing delivery (0.62 s), stale after 0.07 s more: held at 0.70 s,
    # reaching the drives a compute delay (0.01 s) later. Until then it still moves; then not at all
    # until the first new frame (exposed at 1.1 s) has been delivered and acted on.
    assert _moved(t_q, q, 0.60, 0.70) > 1e-3
    assert _moved(t_q, q, 0.72, 1.12) < 1e-12
    assert _recovered(error, t_f, 1.1)


def test_frozen_frames_delay_the_loop_without_unsettling_it():
    metrics, sim, t_q, q, error, t_f = _run(4.0, "faults.freeze_rate=0.3")
    _safe(metrics, sim, q)
    assert metrics["frozen_frames"] >= 0.2 * metrics["frames"]
    assert metrics["max_overshoot_ratio"] < 0.1 and metrics["settling_time_s"] < 3.0
    assert metrics["final_error_px"] < BOUND_PX


@pytest.mark.parametrize("fault", ["glare", "noise"])
def test_bursts_on_the_image_do_not_throw_the_camera_off(fault):
    """Two 0.3 s bursts, during the approach and once settled: the true error never grows beyond
    what it was as the burst began (a glare taken for the spot would pull the camera away)."""
    metrics, sim, t_q, q, error, t_f = _run(4.8, f"faults.{fault}_at=[[0.8, 0.3], [2.0, 0.3]]")
    _safe(metrics, sim, q)
    assert metrics[f"{fault}_frames"] == 30
    for start in (0.8, 2.0):
        at_start = error[np.searchsorted(t_f, start)]
        assert error[(t_f >= start) & (t_f < start + 0.5)].max() <= max(1.2 * at_start, BOUND_PX)
    assert _recovered(error, t_f, 2.3)


def test_encoder_spikes_leave_the_convergence_as_it_was():
    """One reading in twenty off by 0.05 rad (3 degrees) on one joint: the Jacobian of that step is
    wrong, the motion barely changes."""
    metrics, sim, t_q, q, error, t_f = _run(3.5, "faults.encoder_spike_rate=0.05")
    _safe(metrics, sim, q)
    assert metrics["encoder_spikes"] >= 10
    assert metrics["max_overshoot_ratio"] < 0.1 and metrics["settling_time_s"] < 3.0
    assert metrics["final_error_px"] < BOUND_PX


def test_a_stalled_drive_does_not_move_and_resumes_without_a_jump():
    metrics, sim, t_q, q, error, t_f = _run(4.0, "faults.stall_at=[[0.5, 1.0]]")
    _safe(metrics, sim, q)
    assert metrics["stalled_s"] == pytest.approx(1.0)
    assert _moved(t_q, q, 0.51, 1.5) < 1e-12
    rates = np.abs(np.diff(q, axis=0)) / (sim.control_every * sim.dt)
    assert np.all(rates <= sim.plant.velocity_limit * (1 + 1e-9))      # no lunge on release
    still = (t_f > 0.55) & (t_f < 1.5)
    assert np.ptp(error[still]) < 1.0                                   # the camera stayed put
    assert _recovered(error, t_f, 1.5)


def test_with_the_laser_off_the_holder_holds_still_and_finds_the_spot_again():
    metrics, sim, t_q, q, error, t_f = _run(4.0, "faults.lights_off_at=[[1.0, 0.5]]")
    _safe(metrics, sim, q)
    assert metrics["lights_off_frames"] == 25 and metrics["features_lost_frames"] == 25
    # The first dark frame (exposed at 1.0 s) is delivered at 1.02 s: no spot, no command after
    # the compute delay; the first lit one (1.5 s) at 1.52 s.
    assert _moved(t_q, q, 1.04, 1.52) < 1e-12
    assert _recovered(error, t_f, 1.5)


def test_overrunning_control_steps_neither_destabilise_nor_stall_the_loop():
    """One control step in five 50 ms late (2.5 frames): the commands arrive late and in order."""
    metrics, sim, t_q, q, error, t_f = _run(3.5, "faults.overrun_rate=0.2")
    _safe(metrics, sim, q)
    assert metrics["overrun_steps"] >= 20
    assert metrics["max_overshoot_ratio"] < 0.1 and metrics["settling_time_s"] < 3.0
    assert metrics["final_error_px"] < BOUND_PX


def test_no_faults_no_holds_and_the_nominal_results(make_sim):
    """A [faults] table of zeros draws nothing: the metrics of the run without one, and a nominal
    loop is never blind."""
    plain = make_sim("laparoscope_centering", "run.duration_s=1.0").run()
    zeros = make_sim("laparoscope_centering", "run.duration_s=1.0", "faults.drop_rate=0.0").run()
    assert zeros["blind_holds"] == 0 and all(zeros[k] == 0 for k in ("dropped_frames", "overrun_steps"))
    for key in ("final_error_px", "final_measured_error_px", "detection_error_max_px", "frames"):
        assert zeros[key] == plain[key]


def test_faults_are_warnings_in_the_recording(tmp_path):
    import rerun.chunk as rc

    from surgisim.tasks import make_recorder

    path = tmp_path / "r.rrd"
    sc = load("laparoscope_centering", ("faults.drop_at=[[0.2, 0.1]]", "run.duration_s=0.5"))
    _run(0.5, "faults.drop_at=[[0.2, 0.1]]", recorder=make_recorder(sc, path))
    warnings = []
    for chunk in rc.RrdReader(str(path)).stream().to_chunks():
        if chunk.entity_path == "/events":
            batch = chunk.to_record_batch()
            levels, texts = batch.column("TextLog:level").to_pylist(), batch.column("TextLog:text").to_pylist()
            warnings += [text[0] for level, text in zip(levels, texts) if level == ["WARN"]]
    assert warnings == [f"fault (drop): frame of t = {t:g} s dropped" for t in (0.2, 0.22, 0.24, 0.26, 0.28)]


def test_rates_strike_at_their_rate_and_the_draws_follow_the_seed():
    class Frame:
        def __init__(self, t):
            self.t, self.image = t, np.zeros((8, 8, 3), np.uint8)

    def lost(seed):
        injector = FaultInjector(Faults(drop_rate=0.1), seed)
        return [injector.frame(Frame(i * 0.02)) is None for i in range(5000)]

    assert 0.09 < np.mean(lost(0)) < 0.11            # 500 expected, sd 21
    assert lost(0) == lost(0) and lost(0) != lost(1)
