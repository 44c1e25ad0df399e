"""Breathing: the laparoscope keeps a mark on the breathing liver centred (eye-in-hand; seed 003,
"Physiological motions compensation": GPC with a periodic disturbance model for breathing).

The liver moves with breathing (world/phantom.py MovingOrgan, world/motion.py), carrying a
painted mark; the camera on the holder finds it by colour (vision/colour.py). The controller
(control/compensation.py) moves trocar_pitch and trocar_yaw. Its Jacobian (pixels per joint
rad) is identified by least squares over the excitation's frames (below; identification/
jacobian.py), or the calibrated model's at the start, J = L(s*, Z_hat) J_c(q0) (the point
interaction matrix with the believed intrinsics and the depth estimate, the camera Jacobian of
the believed holder model at the start encoders; controller.jacobian = "model", or where the
fit is refused); either is fixed for the run. The disturbance it learns from is the measured
pixel minus J (q - q0), never the organ's motion. Its lead (from a command to the
joints' response) is the compute delay plus the drives' time constant, identified first: for
controller.excitation_s from the start, before the organ moves, pitch and yaw follow a random
binary excitation (identification/excitation.py) and the loop is fitted to the commands and the
encoders (identification/drives.py; seed 003 identifies so before its GPC). Under loop.MIN_FIT,
or with controller.loop_model = "calibrated" (no excitation), the lead is what the calibration
believes ([calibration], calibration.py).

Ground truth, for metrics only (after settle_s: the motion's start and ramp plus 3 periods of
the motion's breathing rate): the mark's true pixel against the goal (residual), its pixel seen from the start pose
(the disturbance: where it would be with the controller off), both in mm too (in the camera
frame, across the line of sight at the mark's depth), and the predictor's estimate of the
disturbance at its horizon against the true one.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim import metrics as m
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_gpc_predictor, check_loop
from surgisim.control import gpc
from surgisim.control.compensation import CompensationParams, Compensator, JointCompensation
from surgisim.control.stages import TakeOver
from surgisim.errors import ScenarioError
from surgisim.features.point import interaction_pixel
from surgisim.fields import choice, num, vector
from surgisim.identification.drives import DriveRecord
from surgisim.identification.loop import loop_model, metrics as loop_metrics
from surgisim.identification.excitation import Excitation
from surgisim.identification.jacobian import fit_jacobian
from surgisim.parts import Measurement
from surgisim.prediction import trust
from surgisim.prediction.harmonic import HarmonicPredictor
from surgisim.prediction.make import make_predictor
from surgisim.runner import Loop
from surgisim.sections import (Calibration, Camera, Faults, Gpc, OrganMotion, Phantom, Robot, Run, TargetMark, TargetVision,
                               Task, Timing)
from surgisim.vision.colour import colour_marker, find_marker
from surgisim.world.motion import rhythms


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class CompensationController(Timing):
    """Disturbance rejection (control/compensation.py): "feedback", "predictive" (feedback plus
    the predicted disturbance) or "gpc" (generalized predictive control on the identified loop,
    the [gpc] table), with the predictor "harmonic" (prediction/harmonic.py),
    "repetitive" (one period back) or "last_sample" (none). breathing_hz and heart_hz are the
    nominal rates the trackers start from and the repetitive predictor's period uses (0: that
    component is not modelled). The Jacobian is identified from the excitation's frames exposed
    before the motion starts (jacobian "identified", identification/jacobian.py; the model's
    where the fit is refused or there is no excitation) or the believed model's at the start (jacobian "model": calibration.py, with the depth
    estimate depth_m), towards desired_px; its lead is the compute delay plus the
    drives' lag (which also smooths the fed-forward rate), identified over excitation_s of a
    random binary excitation of excitation_rate on pitch and yaw from the start, or believed
    (loop_model "calibrated")."""

    mode: str = choice("predictive", "feedback", "predictive", "gpc")
    predictor: str = choice("harmonic", "harmonic", "repetitive", "last_sample")
    gain: float = num(3.0, lo=0.0, lo_open=True)
    breathing_hz: float = num(0.25, lo=0.0)
    heart_hz: float = num(0.0, lo=0.0)
    depth_m: float = num(0.07, lo=0.0, lo_open=True)
    desired_px: tuple = vector([], n=2)                  # empty: the believed principal point
    loop_model: str = choice("identified", "identified", "calibrated")
    excitation_s: float = num(0.8, lo=0.0)               # before the motion starts (motion.start_s)
    excitation_rate: float = num(0.05, lo=0.0, lo_open=True)   # rad/s, pitch and yaw
    jacobian: str = choice("identified", "identified", "model")


def check_breathing(where: str, s) -> None:
    """The breathing task: a breathing organ, and nominal rates its predictor can start from."""
    ctl = s.controller
    if s.motion.breathing_hz <= 0:
        raise ScenarioError(f"{where}: motion.breathing_hz: expected a breathing rate > 0 (the task's settling "
                            f"time and metrics count breathing periods), got {s.motion.breathing_hz:g}")
    if ctl.breathing_hz <= 0 and ctl.heart_hz <= 0:
        raise ScenarioError(f"{where}: controller.breathing_hz: expected a nominal rate > 0 for the predictor "
                            f"(or controller.heart_hz), got {ctl.breathing_hz:g}")
    if ctl.loop_model == "identified" and ctl.excitation_s * ctl.rate_hz < MIN_EXCITATION_PERIODS:
        raise ScenarioError(f"{where}: controller.excitation_s: expected at least {MIN_EXCITATION_PERIODS} control "
                            f"periods ({MIN_EXCITATION_PERIODS / ctl.rate_hz:g} s at {ctl.rate_hz:g} Hz) to identify "
                            f"the loop from, got {ctl.excitation_s:g} (or controller.loop_model = \"calibrated\")")
    if ctl.loop_model == "identified" and ctl.jacobian == "identified" and ctl.excitation_s > s.motion.start_s:
        raise ScenarioError(f"{where}: controller.excitation_s: expected at most motion.start_s "
                            f"({s.motion.start_s:g} s): the Jacobian is fitted from the excitation's frames with the "
                            f"organ still, got {ctl.excitation_s:g} (or controller.jacobian = \"model\")")
    check_gpc_predictor(where, ctl.mode, ctl.predictor, "controller.predictor")
    if ctl.breathing_hz > 0 and 0 < ctl.heart_hz <= ctl.breathing_hz:
        raise ScenarioError(f"{where}: controller.heart_hz: expected a rate above controller.breathing_hz "
                            f"({ctl.breathing_hz:g} Hz), got {ctl.heart_hz:g}")


#: Physiological-motion rejection (after the settling time settle_s, ground truth).
METRICS = ("mode", "predictor", "rms_disturbance_px", "rms_residual_px", "residual_ratio", "residual_ratio_whole",
           "residual_offset_px", "rms_disturbance_mm", "rms_residual_mm", "residual_ratio_mm", "prediction_rms_px",
           "prediction_rms_mm", "freq_error_ratio", "time_unlocked_s", "settle_s", "loop_delay_s", "loop_lag_s", "loop_order",
           "loop_fit_percent", "loop_validation_percent", "jacobian_source", "jacobian_error") + m.COMMON

INPUTS = [0, 1]   # trocar_pitch, trocar_yaw
MIN_EXCITATION_PERIODS = 10
EXCITATION_STREAM = 0xE8C1   # the seed's stream for the excitation's signs
SETTLE_PERIODS = 3


def settle_s(scenario) -> float:
    """When the settled metrics start: the motion's ramp end plus SETTLE_PERIODS breaths."""
    mo = scenario.motion
    return mo.start_s + mo.ramp_s + SETTLE_PERIODS / max(mo.breathing_hz, 1e-9)


class Breathing(Loop):
    def __init__(self, scenario, recorder=None):
        super().__init__(scenario, scenario.run.physics_dt_s, recorder)
        self.load_holder_world("robot", scenario.robot.camera_frame, "robot.camera_frame", camera_on_tool=True)
        sc = scenario
        self.rP = self.add_target_mark()       # the mark in the organ's rest frame
        self.detector = colour_marker(sc.vision.hue, sc.vision)
        ctl = sc.controller
        calibration = self.believed_intrinsics
        self.desired_px = np.array(ctl.desired_px or (calibration.cx, calibration.cy))
        self.q_ref = self.encoders()                  # the joints as read at the start
        self.wMc_ref = self.plant.camera_pose()      # truth, for the disturbance
        Jc, _ = self.model.jacobians(self.q_ref)
        self.J = (interaction_pixel(self.desired_px, ctl.depth_m, calibration) @ Jc)[:, INPUTS]   # the model's
        self.J_source = "model"
        self.excited_q: list = []       # per frame before the take-over: pitch and yaw as the encoders read them
        self.compensator: Compensator | None = None
        self.identified = None          # the loop's DriveModel, identified after the excitation
        if ctl.loop_model == "identified":
            rng = np.random.default_rng([sc.run.seed, EXCITATION_STREAM])
            self.drive_record = DriveRecord(Excitation(4, INPUTS, ctl.excitation_rate, rng))
            self.controller = TakeOver(self.drive_record, lambda t: t >= ctl.excitation_s - 1e-9, self._compensation)
        else:
            self.controller = self._compensation(0.0)
        self.measured_px: list = []     # per processed frame: (u, v), nan when lost
        self.true_px: list = []         # per processed frame (truth)
        self.predictions: list = []     # per control step: (time predicted for, d_hat (2,)) in pixels
        self.rates: list = []           # per control step while locked: (t, the tracked breathing rate Hz)

    def _compensation(self, t: float) -> JointCompensation:
        """The compensator, its lead identified from the excitation's record or believed."""
        sc, ctl = self.scenario, self.scenario.controller
        believed = self.believed_delay_s, self.believed_lag_s
        delay_s, lag_s = believed
        if ctl.loop_model == "identified":
            delay_s, lag_s, self.identified = loop_model(self.drive_record, self.control_every * self.dt,
                                                         sc.robot.encoder_resolution, believed)
        self.lead_s = delay_s + lag_s
        if ctl.loop_model == "identified" and ctl.jacobian == "identified":
            J = fit_jacobian(np.reshape(self.excited_q, (-1, 2)),       # the marks measured at those frames
                             np.reshape(self.measured_px[:len(self.excited_q)], (-1, 2)),
                             np.asarray(sc.robot.encoder_resolution)[INPUTS])
            if J is not None:
                self.J, self.J_source = J, "identified"
        dt = 1.0 / sc.camera.rate_hz
        px_per_m = self.believed_intrinsics.fx / ctl.depth_m
        predictors = [make_predictor(ctl.predictor, dt, ctl.breathing_hz, ctl.heart_hz, px_per_m) for _ in range(2)]
        params = CompensationParams(ctl.mode, ctl.gain, self.lead_s, self.desired_px, 1.0 / ctl.rate_hz,
                                    round(delay_s * ctl.rate_hz), dt, smoothing_s=lag_s,
                                    trust_memory_s=trust.memory_s(ctl.heart_hz, ctl.breathing_hz),
                                    gpc=gpc.law(sc.gpc, ctl.rate_hz, delay_s, lag_s, ctl.gain) if ctl.mode == "gpc" else None)
        self.compensator = Compensator(params, self.J, self.q_ref[INPUTS], predictors)
        return JointCompensation(self.compensator, INPUTS, "mark")

    def mark_point(self, t: float) -> np.ndarray:
        """The mark's world point at time t (truth)."""
        return (self.organ.pose(t) @ self.rP)[:3]

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        return {"mark_px": self.project_truth(wMc, self.mark_point(self.t))}

    def process(self, frame: Frame) -> None:
        blob = find_marker(cv2.cvtColor(frame.image, cv2.COLOR_RGB2HSV), self.detector)
        self.measurement = Measurement(frame.stamp, frame.encoders, {"mark": None if blob is None else blob.uv}, blob)
        self.inform_controller()
        self.measured_px.append(blob.uv if blob is not None else np.full(2, np.nan))
        if self.compensator is None:
            self.excited_q.append(frame.encoders[INPUTS])
        self.true_px.append(frame.truth["mark_px"])

    def command(self) -> np.ndarray:
        """The controller's rates; its prediction and tracked rate kept (for the metrics)."""
        out = super().command()
        ctl = self.compensator
        if ctl is None:
            return out
        if ctl.last_prediction is not None and ctl.last_prediction[0] == self.t + self.lead_s:
            self.predictions.append(ctl.last_prediction)
        predictor = ctl.predictors[0]
        if isinstance(predictor, HarmonicPredictor) and predictor.locked:
            self.rates.append((self.t, predictor.omegas[0] / (2 * np.pi)))
        return out

    def true_jacobian(self) -> np.ndarray:
        """The mark's image motion (px/rad) per pitch and yaw at the start joints, by central
        differences through the true holder (truth)."""
        columns = []
        for i in INPUTS:
            px = []
            for step in (1e-5, -1e-5):
                q = self.q_ref.copy()
                q[i] += step
                wMc = self.plant.holder.frame_pose(self.scenario.robot.camera_frame, q)
                px.append(self.intrinsics.project((np.linalg.inv(wMc) @ np.append(self.mark_point(0.0), 1.0))[:3]))
            columns.append((px[0] - px[1]) / 2e-5)
        return np.column_stack(columns)

    def true_disturbance_px(self, t: float) -> np.ndarray:
        """The mark's pixel from the start pose at time t: its image motion with the controller off."""
        cP = (np.linalg.inv(self.wMc_ref) @ np.append(self.mark_point(t), 1.0))[:3]
        return self.intrinsics.project(cP)

    def task_metrics(self) -> dict:
        """Scored from the motion's ramp end ("whole") and from three breaths later ("settled");
        the residual's RMS about the desired pixel (a constant offset counts; it is also reported
        alone), the disturbance's about its mean."""
        sc, ctl = self.scenario, self.scenario.controller
        ramped = sc.motion.start_s + sc.motion.ramp_s
        settle = settle_s(sc)
        t = np.array(self.history.frame_t)
        after = t >= settle
        out = {"mode": ctl.mode, "predictor": ctl.predictor, "settle_s": settle,
               "features_lost_frames": int(np.isnan(np.array(self.measured_px)[:, 0]).sum()),
               "time_unlocked_s": self.compensator.unlocked_s if self.compensator is not None else 0.0}
        out.update(loop_metrics(self.identified))
        J_true = self.true_jacobian()
        out.update(jacobian_source=self.J_source, jacobian_error=float(np.linalg.norm(self.J - J_true) / np.linalg.norm(J_true)))
        if not after.any():
            return out
        K = self.intrinsics
        disturbance_all = np.array([self.true_disturbance_px(ti) for ti in t])
        residual_all = np.array(self.true_px) - self.desired_px
        whole = t >= ramped
        out["residual_ratio_whole"] = m.rms(residual_all[whole]) / m.rms(
            disturbance_all[whole] - disturbance_all[whole].mean(axis=0))
        disturbance, residual = disturbance_all[after], residual_all[after]
        depth = np.array([(np.linalg.inv(M) @ np.append(self.mark_point(ti), 1.0))[2]
                          for M, ti in zip(np.array(self.history.wMc)[after], t[after])])
        mm_per_px = 1e3 * depth / K.fx
        out.update(rms_disturbance_px=m.rms(disturbance - disturbance.mean(axis=0)), rms_residual_px=m.rms(residual),
                   residual_offset_px=float(np.linalg.norm(residual.mean(axis=0))),
                   rms_disturbance_mm=m.rms((disturbance - disturbance.mean(axis=0)) * mm_per_px[:, None]),
                   rms_residual_mm=m.rms(residual * mm_per_px[:, None]))
        out["residual_ratio"] = out["rms_residual_px"] / out["rms_disturbance_px"]
        out["residual_ratio_mm"] = out["rms_residual_mm"] / out["rms_disturbance_mm"]
        predicted = [(ti, d) for ti, d in self.predictions if settle <= ti <= self.t]
        if predicted:
            errors = np.array([d - self.true_disturbance_px(ti) for ti, d in predicted])
            out["prediction_rms_px"] = m.rms(errors)
            out["prediction_rms_mm"] = out["prediction_rms_px"] * float(np.mean(mm_per_px))
        rates = [(ti, hz) for ti, hz in self.rates if ti >= settle]
        if rates and self.organ.motion is not None:
            ti, hz = np.array(rates).T
            out["freq_error_ratio"] = float(np.median(np.abs(hz / rhythms(self.organ.motion, ti).breathing_hz - 1)))
        return out


TASK = Task("breathing", {"robot": Robot, "camera": Camera, "phantom": Phantom, "motion": OrganMotion,
                        "target": TargetMark, "vision": TargetVision, "controller": CompensationController,
                        "gpc": Gpc, "calibration": Calibration, "run": Run, "faults": Faults},
            METRICS, Breathing, "surgisim.viz.breathing:BreathingRecorder", checks=(check_loop, check_breathing), settle_s=settle_s)
