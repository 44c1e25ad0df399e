"""The multi-rate simulation loop shared by every task, and the run's common metrics.

Every physics step n (time n dt):
  1. on camera steps, the task prepares the lights and a frame is exposed (rendered from the
     camera's pose in PyBullet) and queued with its acquisition latency;
  2. frames whose latency has elapsed reach the task's vision, whose result is the controller's
     measurement;
  3. on control steps, the task's controller turns the measurement and the joint encoders into a
     joint-rate command, which acts after the compute delay (seed 004, "typical dynamic visual
     loop");
  4. the drives respond to the active command (a first-order lag and an acceleration limit, ideal
     by default), joints integrate within their velocity and position limits, PyBullet's robot is
     posed, and the fulcrum error is measured on PyBullet's shaft link.
Before all this the organ (and what lies on it) takes its pose for the time (world/phantom.py
MovingOrgan; still unless the scenario has a [motion] table).
Ground truth goes to the history for metrics, never to the controller. A task (surgisim/tasks/)
subclasses Loop with its scene content, camera pose, vision, control and metrics.
"""
import contextlib
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from surgisim.camera.acquisition import Acquisition, Frame
from surgisim.camera.model import Intrinsics, column_major, gl_projection, gl_view
from surgisim.errors import ScenarioError
from surgisim.fields import resolve
from surgisim.kinematics.joints import integrate, respond, saturate
from surgisim.kinematics.rcm import SHAFT_LINK, FulcrumHolder, fulcrum_error
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.scenario import Scenario
from surgisim.sections import TASKS
from surgisim.world.lights import Flasher, Placed, add_bright_patch, add_patch, add_specular_highlight
from surgisim.world.phantom import MovingOrgan, motion_from_section
from surgisim.world.scene import Lighting, Scene


@dataclass
class History:
    """Per processed frame (times are exposure times, s), and the joint state reached after each
    control step."""

    frame_t: list = field(default_factory=list)
    wMc: list = field(default_factory=list)           # camera pose at the exposure (truth)
    q: list = field(default_factory=list)
    qdot: list = field(default_factory=list)


@contextlib.contextmanager
def loading(source: str, key: str):
    """Turn a file that exists but does not load (bad URDF, bad mesh) into a one-line error.

    Scene and FulcrumHolder raise ValueError; Pinocchio's URDF parser raises ValueError or
    RuntimeError.
    """
    try:
        yield
    except (ValueError, RuntimeError) as exc:
        first_line = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ScenarioError(f"{source}: {key}: {first_line}") from None


def load_phantom(scene: Scene, sc: Scenario) -> tuple[np.ndarray, int, MovingOrgan]:
    """The scenario's [phantom] in the scene, moving as its [motion] says (still without one):
    (wMo at rest, the organ's body, the MovingOrgan). Files that do not load are one-line errors."""
    ph = sc.phantom
    wMo = homogeneous(rpy_matrix([0.0, 0.0, math.radians(ph.yaw_deg)]), ph.position_m)
    with loading(sc.source, "phantom.organ_mesh"):
        organ_body = scene.load_textured_mesh(resolve(ph.organ_mesh), resolve(ph.organ_texture), wMo, collide=True)
    with loading(sc.source, "phantom.cavity_mesh"):
        scene.load_textured_mesh(resolve(ph.cavity_mesh), resolve(ph.cavity_texture), wMo, collide=True)
    motion = sc.sections.get("motion")
    with loading(sc.source, "motion"):
        organ = MovingOrgan(scene, wMo, motion and motion_from_section(motion, sc.run.seed, sc.run.duration_s + 1.0),
                            motion.start_s if motion else 0.0, motion.ramp_s if motion else 0.0)
    return wMo, organ_body, organ


def finite_or_none(metrics: dict) -> dict:
    """JSON-safe metrics: NaN and infinities become None."""
    return {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in metrics.items()}


def steps(period: float, dt: float) -> int:
    return int(round(period / dt))


def run_steps(step, n_steps: int, progress=None) -> float:
    """Call step() n_steps times, reporting the fraction done to progress; the wall time (s)."""
    start = time.perf_counter()
    for i in range(n_steps):
        step()
        if progress is not None:
            progress((i + 1) / n_steps)
    return time.perf_counter() - start


class CameraWorld:
    """A PyBullet scene with one camera, stepped every dt seconds: what Loop and the tasks with
    their own loops (berry, endoscope) share. From the [camera] table: the intrinsics, the GL
    projection and the lighting; the light sits at the camera (the scope's tip)."""

    def __init__(self, camera, dt: float):
        self.dt = dt
        self.scene = Scene()
        self.intrinsics = Intrinsics(camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height)
        self.projection = column_major(gl_projection(self.intrinsics, camera.near_m, camera.far_m))
        self.lighting = Lighting()
        self.n = 0

    @property
    def t(self) -> float:
        return self.n * self.dt

    def close(self) -> None:
        self.scene.close()

    def render(self, wMc: np.ndarray) -> np.ndarray:
        """The camera's RGB image from pose wMc."""
        c = self.intrinsics
        return self.scene.render(column_major(gl_view(wMc)), self.projection, c.width, c.height,
                                 -wMc[:3, 2], self.lighting)


class Loop(CameraWorld):
    """A world (phantom, distractors, one fulcrum holder), a camera, stepped at the physics rate.

    holder_key names the scenario table of the actuated holder ("robot", "instrument");
    tool_frame the URDF link its kinematics are about (the camera, the instrument tip), chosen by
    the scenario key frame_key. exposure_s: how long each exposure lasts (0: an instant), for
    lights that blink.
    """

    def __init__(self, scenario: Scenario, holder_key: str, tool_frame: str, frame_key: str, recorder=None,
                 exposure_s: float = 0.0):
        sc = self.scenario = scenario
        super().__init__(sc.camera, sc.run.physics_dt_s)
        self.wMo, self.organ_body, self.organ = load_phantom(self.scene, sc)
        self._add_distractors()

        cfg = getattr(sc, holder_key)
        self.wMt = homogeneous(rpy_matrix(np.radians(cfg.trocar_rpy_deg)), cfg.trocar_xyz)
        urdf = resolve(cfg.urdf)
        with loading(sc.source, f"{holder_key}.urdf"):
            self.robot, self.links = self.scene.load_robot(urdf, self.wMt)
        if tool_frame not in self.links:
            raise ScenarioError(f"{sc.source}: {frame_key}: no link {tool_frame!r} in {urdf.name} "
                                f"(links: {', '.join(self.links)})")
        with loading(sc.source, f"{holder_key}.urdf"):
            self.holder = FulcrumHolder(urdf, tool_frame, self.wMt)
        self.shaft_link = self.links[SHAFT_LINK]
        self.time_constant = cfg.time_constant_s
        self.accel_limit = np.array(cfg.accel_limit) if cfg.accel_limit else np.full(4, np.inf)
        self.velocity_limit = np.array(cfg.velocity_limit) if cfg.velocity_limit else self.holder.velocity_limit
        q0 = np.array(cfg.q0)
        if np.any(q0 < self.holder.lower) or np.any(q0 > self.holder.upper):
            raise ScenarioError(f"{sc.source}: {holder_key}.q0: expected values within the joint limits "
                                f"{np.round(self.holder.lower, 4).tolist()} .. {np.round(self.holder.upper, 4).tolist()}, "
                                f"got {list(cfg.q0)}")

        c = sc.camera
        self.acquisition = Acquisition(steps(c.latency_s, self.dt), c.noise_std, np.random.default_rng(sc.run.seed))
        self.camera_every = steps(1.0 / c.rate_hz, self.dt)
        self.exposure_s = exposure_s
        self.control_every = steps(1.0 / sc.controller.rate_hz, self.dt)
        self.compute_delay = steps(sc.controller.compute_delay_s, self.dt)

        self.recorder = recorder
        self.q = q0
        self.qdot_cmd = np.zeros(4)
        self.qdot = np.zeros(4)
        self.last_command = np.zeros(4)   # joint rates queued at the last control step
        self._commands: deque = deque()
        self.history = History()
        self.rejected_commands = 0
        self.scene.set_joints(self.robot, self.q)
        self.fulcrum_now = self.fulcrum_max = self.fulcrum_error()

    def _add_distractors(self) -> None:
        """Highlights, bright patches and flashers on the tissue; their world points (truth) go to
        self.distractor_points."""
        sc = self.scenario
        self.distractor_points, self.flashers = [], []
        for x, y, heading_deg in sc.phantom.highlights:
            placed = add_specular_highlight(self.scene, x, y, math.radians(heading_deg), sc.phantom.highlight_size_m)
            self.organ.attach(*self._placed(placed, "phantom.highlights", x, y))
        for x, y, radius in sc.phantom.bright_patches:
            self.organ.attach(*self._placed(add_bright_patch(self.scene, x, y, radius), "phantom.bright_patches", x, y))
        if sc.phantom.flashers and self.organ.motion is not None:
            raise ScenarioError(f"{sc.source}: phantom.flashers: expected none on a moving organ (flashers do not "
                                f"follow its motion), got {[list(f) for f in sc.phantom.flashers]}")
        for x, y, hz in sc.phantom.flashers:
            flasher = Flasher.on_surface(self.scene, x, y, hz)
            self._placed(flasher and Placed(flasher.marker.body, flasher.wMb), "phantom.flashers", x, y)
            self.flashers.append(flasher)

    def add_target_mark(self) -> np.ndarray:
        """The [target] table's painted mark, moving with the organ; its centre in the organ's rest
        frame (homogeneous, truth)."""
        target = self.scenario.target
        placed = add_patch(self.scene, *target.position_m, target.radius_m, (*target.rgb, 1.0))
        if placed is None:
            raise ScenarioError(f"{self.scenario.source}: target.position_m: expected a point above the phantom, "
                                f"got {list(target.position_m)}")
        self.organ.attach(placed.body, placed.wMb)
        return np.linalg.inv(self.wMo) @ placed.wMb[:, 3]

    def _placed(self, placed: Placed | None, key: str, x: float, y: float) -> tuple[int, np.ndarray]:
        if placed is None:
            raise ScenarioError(f"{self.scenario.source}: {key}: expected points above the phantom, got [{x:g}, {y:g}]")
        self.distractor_points.append(placed.wMb[:3, 3])
        return placed.body, placed.wMb

    # --- what a task provides -----------------------------------------------------------------
    def camera_pose(self) -> np.ndarray:
        """wMc of the camera that takes the frames (truth)."""
        raise NotImplementedError

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        """Set the lights for the exposure starting now; returns the ground truth to keep."""
        raise NotImplementedError

    def process(self, frame: Frame) -> None:
        """Vision on a delivered frame: update the measurement the controller reads."""
        raise NotImplementedError

    def command(self) -> np.ndarray:
        """Joint rates from the latest measurement and the encoders (self.q)."""
        raise NotImplementedError

    def task_metrics(self) -> dict:
        raise NotImplementedError

    # --- shared ---------------------------------------------------------------------------------
    def fulcrum_error(self) -> float:
        p, R = self.scene.link_frame(self.robot, self.shaft_link)
        return fulcrum_error(self.wMt[:3, 3], p, R[:, 2])

    def link_pose(self, link: str) -> np.ndarray:
        """World pose of a robot link, as PyBullet has it (truth)."""
        p, R = self.scene.link_frame(self.robot, self.links[link])
        return homogeneous(R, p)

    def project_truth(self, wMc: np.ndarray, wP: np.ndarray | None) -> np.ndarray:
        """Pixel of a world point seen by the true camera; nan when absent, behind or out of view."""
        if wP is not None:
            cP = wMc[:3, :3].T @ (np.asarray(wP) - wMc[:3, 3])   # the rigid inverse
            if cP[2] > 0:
                uv = self.intrinsics.project(cP)
                if self.intrinsics.contains(uv):
                    return uv
        return np.full(2, np.nan)

    def _expose(self) -> None:
        wMc = self.camera_pose()
        for flasher in self.flashers:
            flasher.expose(self.t, self.t + self.exposure_s)
        truth = self.prepare_exposure(wMc)
        truth["wMc"] = wMc
        self.acquisition.expose(self.n, self.render(wMc), self.q.copy(), truth)

    def _deliver(self, frame: Frame) -> None:
        self.history.frame_t.append(frame.step * self.dt)
        self.history.wMc.append(frame.truth["wMc"])
        self.process(frame)

    def _control(self) -> None:
        qdot = self.command()
        if not np.all(np.isfinite(qdot)):  # never let a NaN reach a joint
            qdot = np.zeros_like(qdot)
            self.rejected_commands += 1
        self.last_command = qdot
        self._commands.append((self.n + self.compute_delay, qdot))

    def step(self) -> None:
        """Advance one physics step: expose, deliver, control, actuate (see the module docstring)."""
        if self.organ.motion is not None:
            self.organ.update(self.organ_body, self.t)
        if self.n % self.camera_every == 0:
            self._expose()
        for frame in self.acquisition.delivered(self.n):
            self._deliver(frame)
        if self.n % self.control_every == 0:
            self._control()
        while self._commands and self._commands[0][0] <= self.n:
            self.qdot_cmd = saturate(self._commands.popleft()[1], self.velocity_limit)
        qdot = respond(self.qdot, self.qdot_cmd, self.dt, self.time_constant, self.accel_limit)
        self.q, self.qdot = integrate(self.q, qdot, self.dt, self.holder.lower, self.holder.upper)
        self.scene.set_joints(self.robot, self.q)
        self.fulcrum_now = self.fulcrum_error()
        self.fulcrum_max = max(self.fulcrum_max, self.fulcrum_now)
        control_step = self.n % self.control_every == 0
        self.n += 1
        if control_step:  # the state reached at the end of this step, stamped with its time
            self.history.q.append(self.q.copy())
            self.history.qdot.append(self.qdot.copy())
            if self.recorder is not None:
                self.recorder.state(self)

    def run(self, duration: float | None = None, progress=None) -> dict:
        """Step for duration seconds (the scenario's by default); returns the metrics."""
        n_steps = steps(duration if duration is not None else self.scenario.run.duration_s, self.dt)
        return self.metrics(run_steps(self.step, n_steps, progress))

    def metrics(self, wall_time_s: float) -> dict:
        """The task's metrics (sections.TASKS[task].metrics), None where undefined."""
        sim_time = self.t
        out = {"fulcrum_error_max_m": self.fulcrum_max, "rejected_commands": self.rejected_commands,
               "frames": len(self.history.frame_t), "sim_time_s": sim_time, "wall_time_s": wall_time_s,
               "realtime_factor": sim_time / wall_time_s if wall_time_s > 0 else None}
        out.update(self.task_metrics())
        return finite_or_none({k: out.get(k) for k in TASKS[self.scenario.task].metrics})
