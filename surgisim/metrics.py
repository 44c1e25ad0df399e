"""Run metrics from the recorded history; all from ground truth, none fed back to control.

Image errors are in pixels (true spot projected by the true camera, minus the desired pixel).
"""
import numpy as np

SETTLE_PX = 1.0

#: Every run reports these.
COMMON = ("fulcrum_error_max_m", "features_lost_frames", "rejected_commands", "frames", "sim_time_s",
          "wall_time_s", "realtime_factor")
#: Per task, the metrics a run reports (the keys [expect] may name), in the order they are printed.
CENTERING = ("initial_error_px", "final_error_px", "final_measured_error_px", "settling_time_s",
             "max_overshoot_ratio", "detection_error_max_px") + COMMON
KRUPA = ("retrieval_time_s", "final_error_px", "depth_error_mm", "final_depth_mm", "final_depth_error_mm",
         "jw_relative_error", "jw_stable", "detection_precision", "detection_recall", "final_stage") + COMMON
UNCALIBRATED = ("initial_error_px", "final_error_px", "final_measured_error_px", "settling_time_s",
                "identification_time_s", "final_stage", "broyden_updates", "jacobian_error_initial",
                "jacobian_error_final", "detection_error_max_px") + COMMON
#: Berry's navigation around an unknown object (a free camera, rendered; no holder).
BERRY = ("centre_error_max_px", "size_error_max_ratio", "centre_error_final_px", "travel_angle_deg",
         "distance_variation_ratio", "features_lost_frames", "frames", "sim_time_s", "wall_time_s", "realtime_factor")
ALIGNMENT = ("stage_errors_px", "max_stage_error_px", "final_error_px", "maintained_error_max_px", "stage_done_s", "final_stage",
             "identification_time_s", "broyden_updates", "landmark_held_frames") + COMMON
#: Physiological-motion rejection (after the settling time settle_s, ground truth).
BREATHING = ("mode", "predictor", "rms_disturbance_px", "rms_residual_px", "residual_ratio", "residual_ratio_whole",
             "residual_offset_px", "rms_disturbance_mm", "rms_residual_mm", "residual_ratio_mm", "prediction_rms_px",
             "prediction_rms_mm", "freq_error_ratio", "time_unlocked_s", "settle_s") + COMMON
HEART = ("mode", "predictor", "rms_disturbance_mm", "rms_residual_mm", "residual_ratio", "residual_ratio_whole",
         "residual_offset_mm", "prediction_rms_mm", "freq_error_ratio", "time_unlocked_s", "step_residual_ratio",
         "recovery_time_s", "recovery_beats", "spot_to_target_rms_mm", "mark_lost_frames", "settle_s",
         "final_stage") + COMMON
#: Closed-form free-camera tasks (no rendering, no holder).
VISP_FOUR_POINTS = ("iterations_constant", "iterations_adaptive", "iterations_best", "best_gain_max",
                    "peak_speed_mps", "peak_rate_radps", "best_peak_speed_mps", "best_peak_rate_radps", "wall_time_s")
#: The flexible endoscope on the breathing liver (tasks/endoscope.py; per-period values are lists).
ENDOSCOPE = ("mode", "backlash_compensation", "rms_disturbance_px", "rms_residual_px", "residual_ratio", "residual_ratio_whole",
             "rms_residual_per_period_px", "residual_ratio_per_period", "periods_to_converge", "estimated_period_s",
             "jacobian_relative_error", "tip_arc_error_m", "backlash_deg", "final_stage", "features_lost_frames",
             "frames", "sim_time_s", "wall_time_s", "realtime_factor")
DISCRETE_DELAY = ("gain", "delay_frames", "overshoot_ratio", "settling_frames", "pole_radius", "pole_radius_analytic",
                  "stability_limit", "stability_limit_analytic", "stability_limit_error", "wall_time_s")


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
