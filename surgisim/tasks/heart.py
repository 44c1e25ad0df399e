"""Heart tracking: Krupa's laser-pointing instrument keeps its position relative to a point of the
beating, breathing heart (Ginhoux et al.; seed 003, "Physiological motions compensation": 500 Hz
camera, the perturbation predicted from its harmonics and used as a reference correction).

The krupa task's world, lights, blink detection, cross-ratio depth and stages (identify J_w with
the heart still, retrieve the spots, position at the depth target) run first; the organ then
beats and breathes (world/phantom.py, from motion.start_s). A painted mark on the heart (the
target, found by its hue) defines the point to follow.
From tracking.start_s the compensator (control/compensation.py) drives the tip, with
  y = T - p (m, world axes): the target T measured (vision/surface_point.py: the mark's camera
      ray through the beam's tissue point P, triangulated from the spot centre's pixel and the
      beam) relative to the tip p, both at the laser frame's exposure (its encoders through the
      holder's model);
  x = p (m): the tip's position, from the encoders;
  J = -I: exact, y = d - (x - x_ref) with d = T - x_ref the target's motion.
Each laser frame with the spot centre and the mark gives one sample of the three rows (250 Hz). The goal
y* is y at the take-over: the tip keeps its offset from the target. The law's tip velocity goes
to the pitch, yaw and insertion joints through the tip's position Jacobian (the roll held).
The controller's calibration, each a belief apart from the truth ([calibration], calibration.py):
the camera's pose (its registration to the robot) and intrinsics, the holder's model (the trocar
frame), the LEDs' offsets, the compute delay and the drives' lag.

Ground truth, for metrics only, from the take-over: the mark's centre carried by the organ (the
target; its motion is the disturbance), the relative motion of the tip and the target (the
residual), the beam's true tissue point against the target, the predictor's target motion at
its horizon against the true one, and the recovery after a heart-rate step.
"""
from dataclasses import dataclass, replace

import cv2
import numpy as np

from surgisim import metrics as m
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_fixed_camera, check_gpc_predictor, check_loop
from surgisim.control.compensation import CompensationParams, Compensator, TipCompensation
from surgisim.control import gpc
from surgisim.control.stages import TakeOver
from surgisim.errors import ScenarioError
from surgisim.fields import choice, num, vector
from surgisim.identification.drives import DriveRecord
from surgisim.identification.loop import loop_model, metrics as loop_metrics
from surgisim.prediction import trust
from surgisim.prediction.harmonic import HarmonicPredictor, OscillatorBank
from surgisim.prediction.make import make_predictor
from surgisim.runner import Rows
from surgisim.sections import (Calibration, Faults, FixedCamera, Gpc, Instrument, OrganMotion, Phantom, Run, TargetMark,
                               TargetVision, Task)
from surgisim.tasks import krupa
from surgisim.tasks.krupa import BlinkVision, Krupa, KrupaStages, Lights, check_krupa
from surgisim.vision.colour import colour_marker, find_marker
from surgisim.vision.surface_point import beam_point, plane_normal, target_point
from surgisim.world.motion import rhythms


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class HeartController(KrupaStages):
    """Krupa's stages, then the tracking's law (control/compensation.py): "predictive", "gpc" or "feedback"."""

    mode: str = choice("predictive", "feedback", "predictive", "gpc")


@dataclass(frozen=True)
class Tracking:
    """The heart task: from start_s on (once Krupa's stages have positioned the instrument) the
    compensator (control/compensation.py) keeps the tip where it is then relative to the target
    mark, by controller.mode's law; predictor, gain (1/s) and the nominal rates (Hz) as the
    breathing task's [controller]; the harmonic bank's harmonics and process noise; the lead of
    the prediction is the believed compute delay plus the believed drives' lag (which also smooths
    the fed-forward rate; calibration.py)."""

    predictor: str = choice("harmonic", "harmonic", "repetitive", "last_sample")
    gain: float = num(30.0, lo=0.0, lo_open=True)
    breathing_hz: float = num(0.25, lo=0.0)
    heart_hz: float = num(1.2, lo=0.0)
    start_s: float = num(1.5, lo=0.0)
    harmonics: tuple = vector([3, 6], n=2, lo=1)              # the bank's breathing and heart harmonics
    process_std: tuple = vector([5e-5, 4.5e-4], n=2, lo=0.0)  # their random walks, m/sqrt(s)
    # The bias's random walk, m/sqrt(s): larger, the slow misfit of the bands (a breath the
    # breathing band's rate or harmonics do not follow yet) goes to the bias, which predicts it
    # without a rate, rather than to the heart's harmonics, whose rotation turns it into a rate;
    # but the bias then also takes the misfit of a change of heart rate (docs/tasks/heart.md,
    # "Design notes").
    bias_std: float = num(5e-4, lo=0.0)
    loop_model: str = choice("identified", "identified", "calibrated")   # the lead's delay and lag: see above


def check_heart(where: str, s) -> None:
    """The heart task: the take-over while the heart is still (the tissue's plane is fitted from
    the beam points swept before it)."""
    check_gpc_predictor(where, s.controller.mode, s.tracking.predictor, "tracking.predictor")
    if s.tracking.start_s > s.motion.start_s:
        raise ScenarioError(f"{where}: tracking.start_s: expected at most motion.start_s "
                            f"({s.motion.start_s:g} s): the tissue's plane is fitted from the beam points "
                            f"swept before the take-over, while the heart is still")


#: The metrics a run reports (the names [expect] may use), in print order.
METRICS = ("mode", "predictor", "rms_disturbance_mm", "rms_residual_mm", "residual_ratio", "residual_ratio_whole",
           "residual_offset_mm", "prediction_rms_mm", "target_error_mm", "freq_error_ratio", "time_unlocked_s", "step_residual_ratio",
           "recovery_time_s", "recovery_beats", "spot_to_target_rms_mm", "mark_lost_frames", "settle_s",
           "final_stage", "loop_delay_s", "loop_lag_s", "loop_order", "loop_fit_percent", "loop_validation_percent",
           *(k for k in krupa.METRICS if k != "final_stage"))  # then Krupa's, the common ones last

SETTLE_BREATHS = 2       # breathing periods after the motion's ramp before the metrics count
STEP_WINDOW_BEATS = 2
# The one-beat residual rises and falls with the breathing's phase and from beat to beat: the
# windows after the step meet phases and beats the pre-step range did not (docs/tasks/heart.md).
RECOVERY_MARGIN = 1.25
RATE_BEATS = 2           # the true heart rate for freq_error_ratio: over the last two (nominal) beats
DRIVEN = [0, 1, 2]       # trocar_pitch, trocar_yaw, insertion (the roll is held)


def settle_s(scenario) -> float:
    """When the settled metrics start: SETTLE_BREATHS breaths after the motion's ramp end, not
    before the take-over."""
    motion = scenario.motion
    breathing_period = 1.0 / motion.breathing_hz if motion.breathing_hz > 0 else 0.0
    return max(motion.start_s + motion.ramp_s + SETTLE_BREATHS * breathing_period, scenario.tracking.start_s)


class HeartTracking(Krupa):
    def __init__(self, scenario, recorder=None):
        super().__init__(scenario, recorder)
        self.rP = self.add_target_mark()       # the mark in the organ's rest frame (truth)
        self.mark_detector = colour_marker(scenario.target_vision.hue, scenario.target_vision)
        self.sample: tuple | None = None           # (t, p, P, mark pixel) of the last laser frame with the centre and mark
        self.measured: tuple | None = None         # (t, x, y) of the last sample while tracking
        self.compensator: Compensator | None = None
        self.surface: list = []                    # beam points swept over the still tissue before the take-over
        self.normal: np.ndarray | None = None      # the tissue's normal there, fitted at the take-over
        self.track: list[dict] = []                # per control step while tracking (truth, predictions)
        self.targets = Rows()                      # (exposure time, the target as measured: 3) per sample while tracking
        self.mark_lost_frames = 0                  # laser frames with the spot centre but not the whole mark
        self.drive_record = DriveRecord(self.controller)   # the stages' commands and encoders
        self.controller = TakeOver(self.drive_record, self.ready, self._take_over)
        self.identified = None                     # the loop's DriveModel, identified at the take-over
        self.predictors = self._predictors()       # the compensator's, built here: the filters' import is slow

    def _predictors(self) -> list:
        """One disturbance predictor per axis (x, y, z: world), fed at the laser frames' rate. The
        vertical row sees the most of both rhythms: its trackers give every row's fundamentals."""
        sc, tr = self.scenario, self.scenario.tracking
        sample_s = 2.0 / sc.camera.rate_hz
        bank = replace(OscillatorBank(), harmonics=tuple(int(n) for n in tr.harmonics),
                       process_std=tuple(tr.process_std), bias_std=tr.bias_std)
        vertical = make_predictor(tr.predictor, sample_s, tr.breathing_hz, tr.heart_hz, 1.0, defaults=bank)
        rhythm = vertical if isinstance(vertical, HarmonicPredictor) else None
        return [make_predictor(tr.predictor, sample_s, tr.breathing_hz, tr.heart_hz, 1.0, rhythm=rhythm,
                               defaults=bank) for _ in range(2)] + [vertical]

    # --- perception -----------------------------------------------------------------------------
    def perceive(self, frame: Frame):
        """Each laser frame with the spot centre and the mark (beside the spots, the lasers do not
        hide it) gives a sample y = T - p with x = p, both at its exposure."""
        det = super().perceive(frame)
        t = frame.stamp
        if self.frames[-1]["group"] != "laser" or self.centre is None or self.centre.t != t:
            return det
        blob = find_marker(cv2.cvtColor(frame.image, cv2.COLOR_RGB2HSV), self.mark_detector)
        if blob is None or blob.clipped:
            self.mark_lost_frames += 1
            return det
        wMtip = self.model.tool_pose(frame.encoders)
        P = beam_point(self.wMc_believed, self.believed_intrinsics, self.centre.value, wMtip)
        if self.compensator is None:          # the organ is still until the take-over: its surface
            self.surface.append(P)
        self.sample = (t, wMtip[:3, 3], P, np.array([blob.u, blob.v]))
        if self.compensator is not None:
            x, y = self.features(self.sample)
            self.measured = (t, x, y)
            self.targets.append((frame.t, *(x + y)))
            self.compensator.measure(t, x, y, (0, 1, 2))
        return det

    def features(self, sample: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) = (p, T - p) of a sample (t, p, P, mark pixel)."""
        _, p, P, mark_px = sample
        T = target_point(self.wMc_believed, self.believed_intrinsics, mark_px, P, self.normal)
        return p, T - p

    # --- control --------------------------------------------------------------------------------
    def _take_over(self, t: float) -> TipCompensation:
        """Krupa's stages hand over to the compensator (a TakeOver, control/stages.py)."""
        sc, tr = self.scenario, self.scenario.tracking
        ctl = sc.controller
        normal = plane_normal(np.array(self.surface))
        if normal is None:
            raise ScenarioError(f"{sc.source}: tracking.start_s: the beam swept too little of the tissue before "
                                f"the take-over to fit its plane (controller.identify_rate, identify_time_s)")
        self.normal = normal
        t = self.sample[0]
        x, y = self.features(self.sample)
        sample_s = 2.0 / sc.camera.rate_hz
        delay_s, lag_s = self._loop_model()
        self.lead_s = delay_s + lag_s
        params = CompensationParams(ctl.mode, tr.gain, self.lead_s, y.copy(), 1.0 / ctl.rate_hz,
                                    round(delay_s * ctl.rate_hz), sample_s, smoothing_s=lag_s,
                                    trust_memory_s=trust.memory_s(tr.heart_hz, tr.breathing_hz),
                                    gpc=gpc.law(sc.gpc, ctl.rate_hz, delay_s, lag_s, tr.gain) if ctl.mode == "gpc" else None)
        self.compensator = Compensator(params, -np.eye(3), x, self.predictors)
        self.compensator.measure(t, x, y, (0, 1, 2))
        # truth at the take-over
        self.t_ref = self.t
        self.x_ref = x
        self.T_ref = x + y                     # the target as measured at the take-over
        return TipCompensation(self.compensator, self.model, DRIVEN)

    def _loop_model(self) -> tuple[float, float]:
        """(compute delay, drives' time constant or a higher-order model's mean lag), s, for the
        lead: identified from the stages' record (self.identified), or the calibration's beliefs
        (tracking.loop_model, loop.MIN_FIT)."""
        believed = self.believed_delay_s, self.believed_lag_s
        if self.scenario.tracking.loop_model != "identified":
            return believed
        delay_s, lag_s, self.identified = loop_model(self.drive_record, self.control_every * self.dt,
                                                     self.scenario.instrument.encoder_resolution, believed)
        return delay_s, lag_s

    def ready(self, t: float) -> bool:
        """The take-over: from tracking.start_s, once positioned, with a sample of the target."""
        return t >= self.scenario.tracking.start_s and self.stages.stage == "position" and self.sample is not None

    def command(self) -> np.ndarray:
        q_dot = super().command()
        if self.compensator is not None:
            self._record_truth()
        return q_dot

    # --- truth for metrics ------------------------------------------------------------------------
    def scores_stability(self) -> bool:
        return self.compensator is None          # J_w no longer drives the instrument once tracking

    def true_target(self, t: float) -> np.ndarray:
        return (self.organ.pose(t) @ self.rP)[:3]

    def _record_truth(self) -> None:
        wMtip = self.plant.link_pose("tip")
        hit = self.scene.ray_cast(wMtip[:3, 3] + 1e-4 * wMtip[:3, 2], wMtip[:3, 3] + 0.5 * wMtip[:3, 2])
        vertical = self.compensator.predictors[2]
        record = {"t": self.t, "target": self.true_target(self.t), "tip": wMtip[:3, 3],
                  "spot": None if hit is None else np.asarray(hit[0]),
                  "locked": isinstance(vertical, HarmonicPredictor) and vertical.locked,
                  "heart_hz": vertical.omegas[-1] / (2 * np.pi) if isinstance(vertical, HarmonicPredictor) else None}
        if self.compensator.last_prediction is not None:
            record["predicted_for"], d_hat = self.compensator.last_prediction
            record["target_hat"] = d_hat + self.x_ref
        self.track.append(record)

    def task_metrics(self) -> dict:
        """Scored from the compensated run's start (the take-over, or the motion's ramp end if
        later: "whole") and from the settling time (two breaths later: "settled"), both up to the
        rate step; the residual's RMS about zero (a constant offset counts; it is also reported
        alone), the disturbance's about its mean."""
        out = super().task_metrics()
        sc, tr = self.scenario, self.scenario.tracking
        out.update(mode=sc.controller.mode, predictor=tr.predictor, final_stage="track" if self.compensator else out["final_stage"],
                   mark_lost_frames=self.mark_lost_frames)
        motion = sc.motion
        breathing_period = 1.0 / motion.breathing_hz if motion.breathing_hz > 0 else 0.0
        settle = out["settle_s"] = settle_s(sc)
        if not self.track:
            return out
        out["time_unlocked_s"] = self.compensator.unlocked_s
        out.update(loop_metrics(self.identified))
        t = np.array([r["t"] for r in self.track])
        target = np.array([r["target"] for r in self.track])
        tip = np.array([r["tip"] for r in self.track])
        step_t = motion.rate_step_s if motion.rate_step else np.inf
        window = (t >= settle) & (t < step_t)
        whole = (t >= max(motion.start_s + motion.ramp_s, self.t_ref)) & (t < step_t)
        disturbance = 1e3 * (target - target[0])
        residual = 1e3 * ((target - tip) - (target[0] - tip[0]))
        if whole.any():
            out["residual_ratio_whole"] = m.rms(residual[whole]) / m.rms(disturbance[whole] - disturbance[whole].mean(axis=0))
        if not window.any():
            return out
        out["rms_disturbance_mm"] = m.rms(disturbance[window] - disturbance[window].mean(axis=0))
        out["rms_residual_mm"] = m.rms(residual[window])
        out["residual_offset_mm"] = float(np.linalg.norm(residual[window].mean(axis=0)))
        out["residual_ratio"] = out["rms_residual_mm"] / out["rms_disturbance_mm"]
        offsets = [r["spot"] - r["target"] for k, r in enumerate(self.track) if r["spot"] is not None and window[k]]
        if offsets:
            offsets = 1e3 * np.array(offsets)
            out["spot_to_target_rms_mm"] = m.rms(offsets - offsets.mean(axis=0))
        # the target's motion from the take-over, as predicted at its horizon and as measured at
        # each sample's exposure (what perception and the calibration leave to any law), against
        # the true motion at those times
        true_ref = self.true_target(self.t_ref)
        estimates = {"prediction_rms_mm": [(r["predicted_for"], r["target_hat"]) for r in self.track
                                           if "target_hat" in r and settle <= r["predicted_for"] < min(step_t, self.t)],
                     "target_error_mm": [(row[0], row[1:]) for row in self.targets if settle <= row[0] < step_t]}
        for name, pairs in estimates.items():
            if pairs:
                out[name] = m.rms(1e3 * np.array([(T - self.T_ref) - (self.true_target(te) - true_ref) for te, T in pairs]))
        locked = np.array([r["locked"] for r in self.track])
        if motion.heart_hz > 0 and (locked & (t >= settle)).any():
            # the tracked rate against the rate the heart beat at over its last RATE_BEATS beats
            # (cycles elapsed over that span: its RR variability included, as a monitor's), after
            # the settling time, while locked (the step included)
            use = locked & (t >= settle)
            span = RATE_BEATS / motion.heart_hz
            cycles = rhythms(self.organ.motion, t[use]).heart_phase - rhythms(self.organ.motion, t[use] - span).heart_phase
            tracked = np.array([r["heart_hz"] for r, u in zip(self.track, use) if u])
            out["freq_error_ratio"] = float(np.median(np.abs(tracked / (cycles / (2 * np.pi * span)) - 1)))
        beat = 1.0 / motion.heart_hz if motion.heart_hz > 0 else breathing_period
        if np.isfinite(step_t) and t[-1] > step_t + 2 * STEP_WINDOW_BEATS * beat:
            before = out["rms_residual_mm"]

            def one_beat(lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
                """Residual RMS over one beat, sliding, for windows starting in [lo, hi]."""
                starts = t[(t >= lo) & (t <= hi)]
                return starts, np.array([m.rms(residual[(t >= s) & (t < s + beat)]) for s in starts])

            starts, windowed = one_beat(step_t, t[-1] - beat)
            out["step_residual_ratio"] = float(windowed.max() / before)
            # recovered: back within RECOVERY_MARGIN of the range the one-beat RMS had before the
            # step (1.2x the settled RMS at least), scaled by the rate's change (the same phase
            # error on a faster motion moves the tip as much more)
            _, prior = one_beat(settle, step_t - beat)
            bound = (RECOVERY_MARGIN * (max(1.2 * before, prior.max()) if prior.size else 1.2 * before)
                     * (1 + max(motion.rate_step, 0.0)))
            above = starts[windowed > bound]
            out["recovery_time_s"] = float(above[-1] + beat - step_t) if len(above) else 0.0
            out["recovery_beats"] = out["recovery_time_s"] * motion.heart_hz * (1 + motion.rate_step)
        return out


TASK = Task("heart", {"instrument": Instrument, "camera": FixedCamera, "phantom": Phantom, "motion": OrganMotion,
                    "lights": Lights, "vision": BlinkVision, "target": TargetMark, "target_vision": TargetVision,
                    "controller": HeartController, "tracking": Tracking, "gpc": Gpc, "calibration": Calibration,
                    "run": Run, "faults": Faults}, METRICS, HeartTracking,
            "surgisim.viz.heart:HeartRecorder", checks=(check_loop, check_fixed_camera, check_krupa, check_heart),
            settle_s=settle_s)
