"""Endoscope: a cable-driven flexible endoscope keeps an area of interest of the breathing liver at
the image centre (eye-in-hand at its tip; seed 003, "Breathing motion compensation with a flexible
endoscope"; Ott et al.: 25 Hz, repetitive control, backlash).

World: the liver in its cavity, moving with breathing from motion.start_s (world/phantom.py);
the endoscope (robots/flexible_endoscope.urdf) enters from its base pose wMb (endoscope.base_*),
insertion and roll held, the bending section driven by two motors through the cable transmission
(kinematics/transmission.py: backlash, dead zone, compliance; the bending is truth).
Vision: the textured patch around the image centre of the first frame, followed by template
matching (vision/tracking.py). Control: control/endoscope_servo.py (identification, then the
proportional or repetitive law) commands motor setpoints from pixels and motor encoders only.

Loop, every physics step n (t = n dt): pose the organ for t; apply the motor setpoints whose
compute delay has elapsed; the transmission gives the true bending, posing PyBullet's chain
(continuum.py joint_values); on camera steps expose a frame (rendered from the camera's pose,
Pinocchio's model of the same URDF), queued with camera.latency_s; deliver due frames to the
tracker and the controller; on control steps the controller's setpoints are queued for
compute_delay_s.

Ground truth, for metrics only: the target is the organ point under the template's centre at the
first exposure (a ray cast), carried by the organ. Its true pixel against the goal (residual), and
its pixel from the reference pose, the camera's at motion.start_s (the disturbance: the image
motion with the controller off), per breathing period of the [motion] table's nominal rate; the
true Jacobian at the reference: central differences of that pixel through the continuum model
per motor radian, the transmission without backlash (bending_per_motor); the chain's tip (PyBullet)
against the exact arc's at the end.
"""

from dataclasses import dataclass

import numpy as np

from surgisim import calibration, metrics as m
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_lens, whole_steps
from surgisim.control.endoscope_servo import STAGES, EndoscopeServo, ServoParams
from surgisim.errors import ScenarioError, loading
from surgisim.fields import choice, integer, num, path, vector
from surgisim.kinematics.continuum import arc_pose, polar
from surgisim.kinematics.transmission import backlash_deg, bending_per_motor
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.parts import Measurement
from surgisim.plants.endoscope import CableEndoscope
from surgisim.runner import Loop, Rows
from surgisim.sections import BarePhantom, Calibration, Camera, Faults, OrganMotion, Run, Task, Timing
from surgisim.vision.tracking import PatchParams, PatchTracker


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class FlexibleScope:
    """The flexible endoscope (robots/flexible_endoscope.urdf): its base pose in the world (base z
    the insertion direction), the insertion (m) and roll held, the motors' start positions (rad)."""

    urdf: str = path("robots/flexible_endoscope.urdf")
    base_xyz: tuple = vector([0.0, 0.0, 0.17], n=3)
    base_rpy_deg: tuple = vector([180.0, 0.0, 0.0], n=3)
    insertion_m: float = num(0.03, lo=0.0)
    roll_deg: float = num(0.0)
    motors0_rad: tuple = vector([0.0, 0.0], n=2)


@dataclass(frozen=True)
class CableSection:
    """The cable transmission's truth (kinematics/transmission.py CableTransmission): cable and
    pulley radii (m, m/rad), backlash and dead zone (motor rad), compliance (dimensionless); where
    in its play each cable starts: "drawn" uniformly over the play per run.seed (no one knows
    where a transmission rests), or "centred" on the initial motors. The controller believes it
    centred either way."""

    cable_radius_m: float = num(0.0035, lo=0.0, lo_open=True)
    pulley_radius_m: float = num(0.006, lo=0.0, lo_open=True)
    backlash_rad: float = num(0.05, lo=0.0)
    dead_zone_rad: float = num(0.0, lo=0.0)
    compliance: float = num(0.0, lo=0.0)
    initial_play: str = choice("drawn", "drawn", "centred")


@dataclass(frozen=True)
class PatchVision:
    """Area-of-interest tracking (vision/tracking.py): template side and search margin (px), the
    score below which the patch is lost, the template's centre (empty: the image centre)."""

    template_px: int = integer(24, lo=4)
    search_px: int = integer(12, lo=1)
    min_score: float = num(0.6, lo=-1.0, hi=1.0)
    patch_px: tuple = vector([], n=2)


@dataclass(frozen=True)
class EndoscopeController(Timing):
    """control/endoscope_servo.py: the law (gain 1/s), the repetitive controller (gain k_r, odd Q
    taps, lead, the nominal breathing rate it starts from, the periods it may estimate, s), the backlash
    compensation (with the backlash as calibrated: the transmission's off by calibration.backlash_error,
    calibration.py), the identification moves (motor rad, each stage settle_s)."""

    mode: str = choice("repetitive", "repetitive", "proportional")
    gain: float = num(4.0, lo=0.0, lo_open=True)
    desired_px: tuple = vector([], n=2)
    repetitive_gain: float = num(0.9, lo=0.0, hi=2.0)
    q_taps: int = integer(7, lo=1)
    lead_frames: int = integer(7, lo=0)            # the repetitive learning's phase advance, control periods
    breathing_hz: float = num(0.3, lo=0.0, lo_open=True)
    period_min_s: float = num(2.0, lo=0.0, lo_open=True, hi=60.0)   # breaths of at most a minute
    period_max_s: float = num(6.0, lo=0.0, lo_open=True, hi=60.0)
    backlash_compensation: str = choice("on", "on", "off")
    identify_preload_rad: float = num(0.04, lo=0.0)
    identify_step_rad: float = num(0.02, lo=0.0, lo_open=True)
    identify_settle_s: float = num(0.32, lo=0.0, lo_open=True)


def check_endoscope(where: str, s) -> None:
    """The endoscope task: rates and delays in whole physics steps, control at the camera's rate,
    the identification over (the organ still) before the breathing starts, a breathing to learn, the
    tracked patch's template inside the image (else the first frame would fail)."""
    c, ctl, mo, v, dt = s.camera, s.controller, s.motion, s.vision, s.run.physics_dt_s
    for key, period in (("camera.rate_hz", 1.0 / c.rate_hz), ("camera.latency_s", c.latency_s),
                        ("controller.compute_delay_s", ctl.compute_delay_s)):
        whole_steps(where, key, period, dt)
    check_lens(where, c)
    if s.faults.stall_at:
        raise ScenarioError(f"{where}: faults.stall_at: expected none: the endoscope's motors are ideal position "
                            f"servos (plants/endoscope.py), there is no drive to stall")
    if abs(ctl.rate_hz - c.rate_hz) > 1e-9:
        raise ScenarioError(f"{where}: controller.rate_hz: expected camera.rate_hz ({c.rate_hz:g}: one command per "
                            f"frame), got {ctl.rate_hz:g}")
    if ctl.q_taps % 2 == 0:
        raise ScenarioError(f"{where}: controller.q_taps: expected an odd number (a zero-phase filter), got {ctl.q_taps}")
    if not ctl.period_min_s < 1.0 / ctl.breathing_hz < ctl.period_max_s:
        raise ScenarioError(f"{where}: controller.breathing_hz: expected a period 1 / breathing_hz between "
                            f"controller.period_min_s ({ctl.period_min_s:g} s) and period_max_s "
                            f"({ctl.period_max_s:g} s), got {ctl.breathing_hz:g}")
    if ctl.lead_frames + ctl.q_taps // 2 >= ctl.period_min_s * ctl.rate_hz:
        raise ScenarioError(f"{where}: controller.lead_frames: expected lead_frames + q_taps // 2 < the shortest "
                            f"period in frames ({ctl.period_min_s * ctl.rate_hz:g}), got {ctl.lead_frames}")
    loop = c.latency_s + ctl.compute_delay_s + 1.0 / c.rate_hz
    if ctl.identify_settle_s < loop:
        raise ScenarioError(f"{where}: controller.identify_settle_s: expected at least camera.latency_s + "
                            f"controller.compute_delay_s + a frame ({loop:g} s), got {ctl.identify_settle_s:g}")
    identification = len(STAGES) * ctl.identify_settle_s
    if mo.start_s < identification:
        raise ScenarioError(f"{where}: motion.start_s: expected the organ still until the identification is over "
                            f"(>= {len(STAGES)} x controller.identify_settle_s = {identification:g} s), got {mo.start_s:g}")
    if not mo.breathing_hz > 0:
        raise ScenarioError(f"{where}: motion.breathing_hz: expected a breathing rate > 0 (the disturbance to "
                            f"reject), got {mo.breathing_hz:g}")
    if v.template_px + 2 * v.search_px > min(c.width, c.height):
        raise ScenarioError(f"{where}: vision.search_px: expected vision.template_px + 2 search_px <= the image's "
                            f"smaller side ({min(c.width, c.height)} px), got {v.search_px}")
    centre = v.patch_px or (c.cx, c.cy)     # the template's, cut as vision/tracking.py's PatchTracker does
    left, top = (round(x - (v.template_px - 1) / 2.0) for x in centre)
    if left < 0 or top < 0 or left + v.template_px > c.width or top + v.template_px > c.height:
        key = "vision.patch_px" if v.patch_px else "vision.patch_px (empty: camera.cx, camera.cy)"
        raise ScenarioError(f"{where}: {key}: expected a centre whose vision.template_px ({v.template_px} px) "
                            f"template lies inside the {c.width}x{c.height} image, got [{centre[0]:g}, {centre[1]:g}]")


#: The flexible endoscope on the breathing liver (tasks/endoscope.py; per-period values are lists).
METRICS = ("mode", "backlash_compensation", "rms_disturbance_px", "rms_residual_px", "residual_ratio", "residual_ratio_whole",
           "rms_residual_per_period_px", "residual_ratio_per_period", "periods_to_converge", "estimated_period_s",
           "jacobian_relative_error", "tip_arc_error_m", "backlash_deg", "backlash_estimate_error", "final_stage", "joint_limit_violations",
           "features_lost_frames", "frames", "sim_time_s", "wall_time_s", "realtime_factor", "renderer")

SETTLE_PERIODS = 3       # breathing periods the repetitive controller learns before the overall residual
CONVERGED_RATIO = 0.15   # periods_to_converge: the first period from which every one stays at or below this ratio


def settle_s(scenario) -> float:
    """When the overall residual starts: SETTLE_PERIODS breaths of learning after the ramp's end."""
    mo = scenario.motion
    return mo.start_s + mo.ramp_s + SETTLE_PERIODS / mo.breathing_hz


class Endoscope(Loop):
    def __init__(self, scenario, recorder=None):
        sc = self.scenario = scenario
        super().__init__(sc, sc.run.physics_dt_s, recorder)
        self.load_phantom()
        self.plant = CableEndoscope(self.scene, sc.source, sc.endoscope, sc.transmission, sc.run.seed)

        c, ctl, v = sc.camera, sc.controller, sc.vision
        self.patch = PatchParams(v.template_px, v.search_px, v.min_score)
        self.patch_px = np.array(v.patch_px or (c.cx, c.cy))
        self.desired_px = np.array(ctl.desired_px or (c.cx, c.cy))
        period = 1.0 / ctl.rate_hz
        self.controller = EndoscopeServo(ServoParams(
            ctl.mode, ctl.gain, tuple(self.desired_px), period, ctl.repetitive_gain, ctl.q_taps, ctl.lead_frames,
            1.0 / ctl.breathing_hz, (ctl.period_min_s, ctl.period_max_s),
            calibration.relative(sc.transmission.backlash_rad, self.errors.backlash), ctl.backlash_compensation == "on",
            ctl.identify_preload_rad, ctl.identify_step_rad, ctl.identify_settle_s), self.plant.encoders())
        self.tracker: PatchTracker | None = None
        self.rP: np.ndarray | None = None          # the target in the organ's rest frame (truth)
        self.wMc_ref: np.ndarray | None = None     # the camera at motion.start_s (truth)
        self.bend_ref: np.ndarray | None = None
        self.true_px = Rows()        # per processed frame: the target's true pixel
        self.measured_px = Rows()    # per processed frame: the tracked pixel, nan when lost

    def target_px(self, wMc: np.ndarray, t: float) -> np.ndarray:
        """The target's true pixel seen from wMc at time t."""
        cP = np.linalg.solve(wMc, self.organ.pose(t) @ self.rP)[:3]
        return self.intrinsics.project(cP)

    def _start_tracking(self, frame: Frame) -> None:
        sc = self.scenario
        with loading(sc.source, "vision.patch_px"):
            self.tracker = PatchTracker(self.patch, frame.image, self.patch_px)
        wMc, t = frame.truth["wMc"], frame.step * self.dt
        ray = wMc[:3, :3] @ np.append(self.intrinsics.normalized(self.tracker.uv), 1.0)
        hit = self.scene.ray_cast(wMc[:3, 3], wMc[:3, 3] + sc.camera.far_m * ray / np.linalg.norm(ray))
        if hit is None:
            raise ScenarioError(f"{sc.source}: vision.patch_px: expected a pixel that sees the organ, "
                                f"got {self.tracker.uv.tolist()}")
        self.rP = np.linalg.solve(self.organ.pose(t), np.append(hit[0], 1.0))

    def process(self, frame: Frame) -> None:
        """Track the patch on a delivered frame and give the controller its pixel and encoders."""
        if self.tracker is None:
            self._start_tracking(frame)
        match = self.tracker(frame.image)
        self.measurement = Measurement(frame.stamp, frame.encoders, {"patch": match.uv}, match)
        self.inform_controller()
        t = frame.t
        self.true_px.append(self.target_px(frame.truth["wMc"], t))
        self.measured_px.append(match.uv if match.uv is not None else np.full(2, np.nan))

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        """The reference for the disturbance: the camera at motion.start_s."""
        if self.wMc_ref is None and self.t >= self.scenario.motion.start_s - 1e-9:
            self.wMc_ref, self.bend_ref = wMc, self.plant.bend.copy()
        return {}

    def command(self) -> np.ndarray | None:
        """Motor setpoints, once the patch is followed (before: hold)."""
        return None if self.tracker is None else super().command()

    # --- metrics (ground truth) -------------------------------------------------------------
    def true_jacobian(self, h: float = 1e-6) -> np.ndarray:
        """d(u, v) / d(motor) (px/rad) at the reference, the organ at rest (central differences)."""
        k = bending_per_motor(self.plant.params)
        columns = []
        for i in range(2):
            pixels = []
            for sign in (1.0, -1.0):
                bend = self.bend_ref.copy()
                bend[i] += sign * h
                wMc = self.plant.model.tool_pose(self.plant.controls(bend))
                pixels.append(self.target_px(wMc, self.scenario.motion.start_s))
            columns.append(k * (pixels[0] - pixels[1]) / (2 * h))
        return np.column_stack(columns)

    def tip_arc_error(self) -> float:
        """|PyBullet chain tip - exact constant-curvature tip| (m) at the current bending."""
        plant = self.plant
        x = plant.controls()
        theta, phi = polar(x[2:])
        exact = plant.wMb @ homogeneous(rpy_matrix([0.0, 0.0, x[1]]), [0.0, 0.0, x[0]]) \
            @ arc_pose(theta, phi, plant.model.length)
        chain, _ = self.scene.link_frame(plant.robot, plant.links["tip"])
        return float(np.linalg.norm(chain - exact[:3, 3]))

    def period_metrics(self, t: np.ndarray, residual: np.ndarray, disturbance: np.ndarray) -> dict:
        """Per whole breathing period of the motion's nominal rate from the ramp's end: residual RMS
        (px) and its ratio to the disturbance's RMS about its mean."""
        mo = self.scenario.motion
        period, start = 1.0 / mo.breathing_hz, mo.start_s + mo.ramp_s
        mean = disturbance[t >= start].mean(axis=0)
        rms_per, ratios = [], []
        for k in range(int((t[-1] - start) / period + 1e-9)):
            inside = (t >= start + k * period) & (t < start + (k + 1) * period)
            rms_per.append(m.rms(residual[inside]))
            ratios.append(rms_per[-1] / m.rms(disturbance[inside] - mean))
        # converged: the first period from which every later one stays at or below the bound
        last_above = max((k for k, r in enumerate(ratios) if not r <= CONVERGED_RATIO), default=-1)
        converged = last_above + 2 if last_above + 1 < len(ratios) else None
        return {"rms_residual_per_period_px": rms_per, "residual_ratio_per_period": ratios,
                "periods_to_converge": converged}

    def task_metrics(self) -> dict:
        sc, ctl = self.scenario, self.controller
        out = {"mode": sc.controller.mode, "backlash_compensation": sc.controller.backlash_compensation,
               "backlash_deg": backlash_deg(self.plant.params), "tip_arc_error_m": self.tip_arc_error(),
               "features_lost_frames": int(np.isnan(np.array(self.measured_px)[:, 0]).sum()) if self.measured_px else 0,
               "estimated_period_s": ctl.period_estimate_s, "final_stage": ctl.stage}
        if ctl.J_hat is not None and self.bend_ref is not None:
            J = self.true_jacobian()
            out["jacobian_relative_error"] = float(np.linalg.norm(ctl.J_hat - J) / np.linalg.norm(J))
        if ctl.backlash_hat is not None and sc.transmission.backlash_rad > 0:
            out["backlash_estimate_error"] = float(np.abs(ctl.backlash_hat / sc.transmission.backlash_rad - 1).max())
        mo = sc.motion
        t = np.array(self.history.frame_t)
        if self.wMc_ref is not None and len(t) and t[-1] >= mo.start_s + mo.ramp_s + 1.0 / mo.breathing_hz:
            residual = np.array(self.true_px) - self.desired_px
            disturbance = np.array([self.target_px(self.wMc_ref, ti) for ti in t])
            out.update(self.period_metrics(t, residual, disturbance))
            whole = t >= mo.start_s + mo.ramp_s
            out["residual_ratio_whole"] = m.rms(residual[whole]) / m.rms(disturbance[whole] - disturbance[whole].mean(axis=0))
            after = t >= settle_s(sc)
            if after.any():
                out["rms_residual_px"] = m.rms(residual[after])
                out["rms_disturbance_px"] = m.rms(disturbance[after] - disturbance[after].mean(axis=0))
                out["residual_ratio"] = out["rms_residual_px"] / out["rms_disturbance_px"]
        return out


TASK = Task("endoscope", {"endoscope": FlexibleScope, "transmission": CableSection, "camera": Camera,
                        "phantom": BarePhantom, "motion": OrganMotion, "vision": PatchVision,
                        "controller": EndoscopeController, "calibration": Calibration, "run": Run, "faults": Faults},
            METRICS, Endoscope,
            "surgisim.viz.endoscope:EndoscopeRecorder", checks=(check_endoscope,), settle_s=settle_s)
