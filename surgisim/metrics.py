"""Helpers for the run metrics the tasks compute from their history (each task's METRICS lists
its own; most come from ground truth, a few from what vision or the controller reported, such as
features_lost_frames or final_stage); none is fed back to control.

Image errors are in pixels (true spot projected by the true camera, minus the desired pixel).
"""
import numpy as np

SETTLE_PX = 1.0

#: Every run of a fulcrum holder reports these (runner.Loop.metrics; the plant's counts of
#: physics steps beyond its limits, plants/fulcrum.py).
COMMON = ("fulcrum_error_max_m", "joint_limit_violations", "velocity_limit_violations", "features_lost_frames",
          "rejected_commands", "frames", "sim_time_s", "wall_time_s", "realtime_factor", "renderer")


def rms(x: np.ndarray) -> float:
    """Root mean square of the rows' norms, (n, k) or (n,)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(np.sum(x.reshape(len(x), -1) ** 2, axis=1))))


def settling_time(t: np.ndarray, err: np.ndarray, band: float = SETTLE_PX) -> float | None:
    """First time after which the error stays below band until the end; None if it never does."""
    outside = np.flatnonzero(~(err < band))
    if len(outside) == 0:
        return float(t[0])
    if outside[-1] == len(err) - 1:
        return None
    return float(t[outside[-1] + 1])


def max_overshoot_ratio(e: np.ndarray) -> float:
    """Largest excursion past the goal along the initial error direction, over the initial error.

    e: (n, 2) error vectors (true - desired), first row the initial error.
    """
    e0 = e[0]
    n0 = np.linalg.norm(e0)
    if n0 == 0:
        return 0.0
    along = e @ (e0 / n0)
    return float(max(0.0, -along.min()) / n0)
