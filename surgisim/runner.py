"""The multi-rate simulation loop: physics, camera, vision, control, and the run's metrics.

Every physics step n (time n dt):
  1. on camera steps, the laser is re-cast and a frame is exposed (rendered from the camera link's
     pose in PyBullet) and queued with its acquisition latency;
  2. frames whose latency has elapsed reach vision, whose result is the controller's measurement;
  3. on control steps, the controller turns the latest measurement and the joint encoders into a
     joint-rate command, which acts after the compute delay (seed 004, "typical dynamic visual
     loop");
  4. joints integrate the active command within their velocity and position limits, PyBullet's
     robot is posed, and the fulcrum error is measured on PyBullet's shaft link.
Ground truth (true spot, camera pose) goes to the history for metrics, never to the controller.
"""
import contextlib
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from surgisim import metrics as m
from surgisim.camera.acquisition import Acquisition, Frame
from surgisim.camera.model import Intrinsics, column_major, gl_projection, gl_view
from surgisim.control.ibvs import PointIBVS, PointServoParams
from surgisim.kinematics.joints import integrate, saturate
from surgisim.kinematics.rcm import SHAFT_LINK, FulcrumHolder, fulcrum_error
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.scenario import Scenario, ScenarioError, resolve
from surgisim.vision.spots import SpotDetectorParams, detect_spot
from surgisim.world.lights import LaserPointer, add_specular_highlight
from surgisim.world.scene import Lighting, Scene


@dataclass
class History:
    """Per processed frame (times are exposure times, s) and per control step (times after it)."""

    frame_t: list = field(default_factory=list)
    measured_px: list = field(default_factory=list)   # (u, v) or (nan, nan) when lost
    true_px: list = field(default_factory=list)       # (u, v) or (nan, nan) when not in view (truth)
    wMc: list = field(default_factory=list)           # camera pose at the exposure (truth)
    control_t: list = field(default_factory=list)
    q: list = field(default_factory=list)
    qdot: list = field(default_factory=list)


@contextlib.contextmanager
def _loading(source: str, key: str):
    """Turn a file that exists but does not load (bad URDF, bad mesh) into a one-line error.

    Scene and FulcrumHolder raise ValueError; Pinocchio's URDF parser raises ValueError or
    RuntimeError.
    """
    try:
        yield
    except (ValueError, RuntimeError) as exc:
        first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ScenarioError(f"{source}: {key}: {first_line}") from None


def _finite_or_none(value):
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _steps(period: float, dt: float) -> int:
    return int(round(period / dt))


class Simulation:
    """One scenario's world, robot, camera and controller, stepped at the physics rate."""

    def __init__(self, scenario: Scenario, recorder=None):
        sc = self.scenario = scenario
        self.dt = sc.run.physics_dt_s
        self.scene = Scene()
        ph = sc.phantom
        self.wMo = homogeneous(rpy_matrix([0.0, 0.0, math.radians(ph.yaw_deg)]), ph.position_m)
        with _loading(sc.source, "phantom.organ_mesh"):
            self.organ_body = self.scene.load_textured_mesh(resolve(ph.organ_mesh), resolve(ph.organ_texture),
                                                            self.wMo, collide=True)
        with _loading(sc.source, "phantom.cavity_mesh"):
            self.scene.load_textured_mesh(resolve(ph.cavity_mesh), resolve(ph.cavity_texture), self.wMo, collide=True)
        self.wMt = homogeneous(rpy_matrix(np.radians(sc.robot.trocar_rpy_deg)), sc.robot.trocar_xyz)
        urdf = resolve(sc.robot.urdf)
        with _loading(sc.source, "robot.urdf"):
            self.robot, links = self.scene.load_robot(urdf, self.wMt)
        with _loading(sc.source, "robot.camera_frame"):
            self.holder = FulcrumHolder(urdf, sc.robot.camera_frame, self.wMt)
        self.camera_link, self.shaft_link = links[sc.robot.camera_frame], links[SHAFT_LINK]
        q0 = np.array(sc.robot.q0)
        if np.any(q0 < self.holder.lower) or np.any(q0 > self.holder.upper):
            raise ScenarioError(f"{sc.source}: robot.q0: expected values within the joint limits "
                                f"{np.round(self.holder.lower, 4).tolist()} .. {np.round(self.holder.upper, 4).tolist()}, "
                                f"got {list(sc.robot.q0)}")
        self.laser = LaserPointer(self.scene, sc.laser.origin_m, sc.laser.aim_m, sc.laser.spot_radius_m)
        for x, y, heading_deg in sc.phantom.highlights:
            if add_specular_highlight(self.scene, x, y, math.radians(heading_deg), sc.phantom.highlight_size_m) is None:
                raise ScenarioError(f"{sc.source}: phantom.highlights: expected points above the phantom, "
                                    f"got [{x:g}, {y:g}]")

        c = sc.camera
        self.intrinsics = Intrinsics(c.fx, c.fy, c.cx, c.cy, c.width, c.height)
        self.projection = column_major(gl_projection(self.intrinsics, c.near_m, c.far_m))
        self.lighting = Lighting()
        calibration = (Intrinsics(*sc.controller.intrinsics, c.width, c.height)
                       if sc.controller.intrinsics else self.intrinsics)
        self.desired_px = np.array(sc.controller.desired_px or (calibration.cx, calibration.cy))
        ctl = sc.controller
        self.controller = PointIBVS(PointServoParams(ctl.gain, ctl.dof, ctl.interaction, ctl.depth_m,
                                                     self.desired_px), self.holder, calibration)
        self.detector = SpotDetectorParams(sc.vision.threshold, sc.vision.min_area_px, sc.vision.max_area_px,
                                           sc.vision.max_elongation)
        self.acquisition = Acquisition(_steps(c.latency_s, self.dt), c.noise_std, np.random.default_rng(sc.run.seed))
        self.camera_every = _steps(1.0 / c.rate_hz, self.dt)
        self.control_every = _steps(1.0 / ctl.rate_hz, self.dt)
        self.compute_delay = _steps(ctl.compute_delay_s, self.dt)

        self.recorder = recorder
        self.n = 0
        self.q = q0
        self.qdot_cmd = np.zeros(4)
        self.qdot = np.zeros(4)
        self.measurement: np.ndarray | None = None
        self._commands: deque = deque()
        self.history = History()
        self.rejected_commands = 0
        self.scene.set_joints(self.robot, self.q)
        self.fulcrum_now = self.fulcrum_max = self.fulcrum_error()
        if recorder is not None:
            recorder.start(self)

    @property
    def t(self) -> float:
        return self.n * self.dt

    def close(self) -> None:
        self.scene.close()

    # --- ground truth -------------------------------------------------------------------------
    def camera_pose(self) -> np.ndarray:
        """wMc of the camera link as PyBullet has it (truth)."""
        return homogeneous(*self.scene.link_frame(self.robot, self.camera_link)[::-1])

    def fulcrum_error(self) -> float:
        p, R = self.scene.link_frame(self.robot, self.shaft_link)
        return fulcrum_error(self.wMt[:3, 3], p, R[:, 2])

    def true_spot_px(self, wMc: np.ndarray) -> np.ndarray:
        """Projection of the true spot by the true camera; nan when absent or out of view."""
        spot = self.laser.spot
        if spot is not None:
            cP = (np.linalg.inv(wMc) @ np.append(spot.point, 1.0))[:3]
            if cP[2] > 0:
                uv = self.intrinsics.project(cP)
                if self.intrinsics.contains(uv):
                    return uv
        return np.full(2, np.nan)

    # --- the loop -----------------------------------------------------------------------------
    def render(self, wMc: np.ndarray) -> np.ndarray:
        """The camera's RGB image from pose wMc; the light sits at the scope tip."""
        c = self.intrinsics
        return self.scene.render(column_major(gl_view(wMc)), self.projection, c.width, c.height,
                                 -wMc[:3, 2], self.lighting)

    def _expose(self) -> None:
        self.laser.update()
        wMc = self.camera_pose()
        self.acquisition.expose(self.n, self.render(wMc), {"wMc": wMc, "spot_px": self.true_spot_px(wMc)})

    def _process(self, frame: Frame) -> None:
        det = detect_spot(frame.image, self.detector)
        self.measurement = det.spot.uv if det.spot is not None else None
        h = self.history
        h.frame_t.append(frame.step * self.dt)
        h.measured_px.append(self.measurement if self.measurement is not None else np.full(2, np.nan))
        h.true_px.append(frame.truth["spot_px"])
        h.wMc.append(frame.truth["wMc"])
        if self.recorder is not None:
            self.recorder.frame(self, frame, det)

    def _control(self) -> None:
        qdot = self.controller.command(self.measurement, self.q.copy())
        if not np.all(np.isfinite(qdot)):  # never let a NaN reach a joint
            qdot = np.zeros_like(qdot)
            self.rejected_commands += 1
        self._commands.append((self.n + self.compute_delay, qdot))

    def step(self) -> None:
        """Advance one physics step: expose, deliver, control, actuate (see the module docstring)."""
        if self.n % self.camera_every == 0:
            self._expose()
        for frame in self.acquisition.delivered(self.n):
            self._process(frame)
        if self.n % self.control_every == 0:
            self._control()
        while self._commands and self._commands[0][0] <= self.n:
            self.qdot_cmd = saturate(self._commands.popleft()[1], self.holder.velocity_limit)
        self.q, self.qdot = integrate(self.q, self.qdot_cmd, self.dt, self.holder.lower, self.holder.upper)
        self.scene.set_joints(self.robot, self.q)
        self.fulcrum_now = self.fulcrum_error()
        self.fulcrum_max = max(self.fulcrum_max, self.fulcrum_now)
        control_step = self.n % self.control_every == 0
        self.n += 1
        if control_step:  # the state reached at the end of this step, stamped with its time
            self.history.control_t.append(self.t)
            self.history.q.append(self.q.copy())
            self.history.qdot.append(self.qdot.copy())
            if self.recorder is not None:
                self.recorder.state(self)

    def run(self, duration: float | None = None, progress=None) -> dict:
        """Step for duration seconds (the scenario's by default); returns the metrics."""
        steps = _steps(duration if duration is not None else self.scenario.run.duration_s, self.dt)
        start = time.perf_counter()
        for i in range(steps):
            self.step()
            if progress is not None:
                progress((i + 1) / steps)
        wall = time.perf_counter() - start
        return self.metrics(wall)

    def metrics(self, wall_time_s: float) -> dict:
        """The run's metrics (metrics.METRICS), from ground truth; None where undefined (no frame
        processed yet; overshoot once the spot left the view)."""
        h = self.history
        sim_time = self.t
        out = dict.fromkeys(m.METRICS)
        out.update(fulcrum_error_max_m=self.fulcrum_max, rejected_commands=self.rejected_commands,
                   frames=len(h.frame_t), sim_time_s=sim_time, wall_time_s=wall_time_s,
                   realtime_factor=sim_time / wall_time_s if wall_time_s > 0 else None)
        if not h.frame_t:
            return out
        t = np.array(h.frame_t)
        e_true = np.array(h.true_px) - self.desired_px
        e_meas = np.array(h.measured_px) - self.desired_px
        err = np.linalg.norm(e_true, axis=1)
        found = ~np.isnan(e_meas[:, 0])
        in_view = ~np.isnan(err)
        detection_error = np.linalg.norm(np.array(h.measured_px) - np.array(h.true_px), axis=1)[found & in_view]
        out.update(
            initial_error_px=float(err[0]),
            final_error_px=float(err[-1]),
            final_measured_error_px=float(np.linalg.norm(e_meas[-1])),
            settling_time_s=m.settling_time(t, err),
            max_overshoot_ratio=m.max_overshoot_ratio(e_true) if in_view.all() else None,
            detection_error_max_px=float(detection_error.max()) if len(detection_error) else None,
            features_lost_frames=int((~found).sum()),
        )
        return {k: _finite_or_none(v) for k, v in out.items()}
