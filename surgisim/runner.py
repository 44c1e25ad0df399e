"""The one simulation loop every rendered task runs in, and the run's common metrics.

A Loop holds a world (a PyBullet scene with the phantom and the task's content), a camera, and
four parts with one small interface each (docs/architecture.md): the plant (surgisim/plants/:
what is actuated and what its encoders read), the perception (a delivered frame to the
measurement), the controller (the measurement and the encoders to a command, or None: hold
still) and the observers (recorders and metrics). The loop owns time. Every physics step n
(time n dt):
  1. the organ (and what lies on it) takes its pose for the time (world/phantom.py MovingOrgan;
     still unless the scenario has a [motion] table);
  2. commands whose compute delay has elapsed reach the plant;
  3. on camera steps the task prepares the exposure (lights, truth) and a frame is exposed
     (rendered from the camera's pose in PyBullet, the encoders latched) and queued with its
     acquisition latency (camera/acquisition.py). With camera.blur_samples > 1 the frame is the
     mean of that many renders spread over camera.exposure_s from the step (motion blur), and
     with camera.readout_s > 0 its rows are exposed one after another over that time (a rolling
     shutter, in camera.readout_bands bands of rows, each rendered at its middle row's time):
     for each render the organ is posed for its time and the plant as it will be then under the
     command it has (plant.ahead); the task's lights stay as prepared at the exposure's start;
  4. frames whose latency has elapsed reach the perception, whose result is the controller's
     measurement;
  5. on control steps the controller's command is queued for the compute delay (seed 004,
     "typical dynamic visual loop"); a command that is due at once reaches the plant now. A loop
     whose newest measurement is stale (older than the latency and 2.5 frame periods: two frames
     lost in a row) holds the plant still instead, as a real loop's watchdog does (blind_holds);
  6. the plant advances over the step (plants/: drives, limits, integration).
Faults of a [faults] table strike where they happen (faults.py): at delivery (dropped, frozen,
glare, noise), at encoder readings, on the drives, on the task's lights (self.lights_on) and on
the command's delay.
Ground truth goes to the history and the metrics, never to the controller: what a controller is
told of the camera, the robot and the loop is a belief, off the truth by the [calibration]
table's errors (calibration.py; self.errors, self.believed_*, self.model). A task (surgisim/tasks/)
subclasses Loop with its world's content, its plant, perception, controller and metrics.
"""
import contextlib
import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from surgisim import calibration
from surgisim.camera.acquisition import Acquisition, Frame
from surgisim.camera.model import Intrinsics, column_major, gl_projection, gl_view
from surgisim.errors import ScenarioError, loading
from surgisim.faults import FaultInjector
from surgisim.fields import resolve
from surgisim.interrupt import BrokenContract, PartFailure, building
from surgisim.kinematics.rcm import FulcrumHolder
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.parts import find_class
from surgisim.plants.fulcrum import FulcrumPlant
from surgisim.scenario import Scenario
from surgisim.world.gl_renderer import RENDERER_VARIABLE, GLUnavailable
from surgisim.world.lights import Flasher, Placed, add_bright_patch, add_patch, add_specular_highlight
from surgisim.world.phantom import MovingOrgan, motion_from_section
from surgisim.world.scene import Lighting, Scene


class Rows:
    """Rows of one shape (the first row's), appended one at a time into one float64 array that
    doubles when full: 8 bytes a number, where a list of small numpy arrays costs about 100 bytes
    of object per row besides. Read like a list of rows (len, indexing, iteration: views) or
    whole, (n, *shape): np.array(rows) a copy, rows.array a view."""

    def __init__(self):
        self._data: np.ndarray | None = None
        self._n = 0

    def append(self, row) -> None:
        if self._data is None:
            self._data = np.empty((16, *np.shape(row)))
        elif self._n == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[self._n] = row
        self._n += 1

    @property
    def array(self) -> np.ndarray:
        """The rows so far, (n, *shape) (a view; (0,) before the first)."""
        return np.empty(0) if self._data is None else self._data[:self._n]

    def __array__(self, dtype=None, copy=None):
        rows = self.array if dtype is None else self.array.astype(dtype, copy=False)
        return rows.copy() if copy else rows      # np.array copies (the rows stay the run's), np.asarray need not

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, index):
        return self.array[index]

    def __iter__(self):
        return iter(self.array)


@dataclass
class History:
    """Per delivered frame (times are exposure times, s), and the plant's encoders after each
    control step; each a Rows."""

    frame_t: Rows = field(default_factory=Rows)
    wMc: Rows = field(default_factory=Rows)           # camera pose at the exposure (truth)
    q: Rows = field(default_factory=Rows)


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
                            motion.start_s if motion else 0.0, motion.ramp_s if motion else 0.0, sc.run.physics_dt_s)
    return wMo, organ_body, organ


def reported(metrics: dict, names: tuple) -> dict:
    """The metrics a task declares (its Task.metrics), in that order, JSON-safe: NaN and infinities
    become None, an undefined one None. A metric computed but not declared is a defect in the task
    (it would be dropped silently): AssertionError."""
    undeclared = set(metrics) - set(names)
    assert not undeclared, f"metrics computed but not declared in the task's METRICS: {sorted(undeclared)}"
    return {k: None if isinstance(v := metrics.get(k), float) and not math.isfinite(v) else v for k in names}


def steps(period: float, dt: float) -> int:
    return int(round(period / dt))


def run_steps(step, n_steps: int, progress=None, stop=None) -> int:
    """Call step() n_steps times, reporting the fraction done to progress, until stop() (polled
    between steps: interrupt.StopRequests) asks to end; the number of steps taken."""
    for i in range(n_steps):
        if stop is not None and stop():
            return i
        step()
        if progress is not None:
            progress((i + 1) / n_steps)
    return n_steps


class Loop:
    """A PyBullet scene with one camera, stepped every dt seconds, and the task's plant.

    From the [camera] table: the intrinsics, the GL projection, the lighting (the light sits at
    the camera, the scope's tip), the frame rate, latency and noise; from [controller]: the control
    rate and compute delay (the camera's rate and none where the table has no timing keys).
    A task sets self.plant, and self.organ (with self.organ_body) when its world has a phantom.
    """

    def __init__(self, scenario: Scenario, dt: float, recorder=None):
        sc = self.scenario = scenario
        c = sc.camera
        self.dt = dt
        self.n = 0
        try:
            self.scene = Scene(c.renderer, c.render_process)
        except GLUnavailable as exc:
            asked = (f"\"auto\" with {RENDERER_VARIABLE}=gl" if c.renderer == "auto" else "\"gl\"")
            raise ScenarioError(f"{sc.source}: camera.renderer: expected a renderer this process can use, got "
                                f"{asked} (no EGL context: {exc}); \"auto\" alone falls back to tiny") from None
        self.intrinsics = Intrinsics(c.fx, c.fy, c.cx, c.cy, c.width, c.height)
        # What the controllers believe (calibration.py): the truth where the task has no [calibration].
        self.errors = calibration.draw(sc.sections.get("calibration"), sc.run.seed)
        self.believed_intrinsics = calibration.intrinsics(self.intrinsics, self.errors)
        self.projection = column_major(gl_projection(self.intrinsics, c.near_m, c.far_m))
        self.lighting = Lighting()
        self.acquisition = Acquisition(steps(c.latency_s, dt), c.noise_std, np.random.default_rng(sc.run.seed),
                                       self.errors.timestamp_jitter_s,
                                       np.random.default_rng([sc.run.seed, calibration.STAMP_STREAM]))
        self.camera_every = steps(1.0 / c.rate_hz, dt)
        self.exposure_s = c.exposure_s            # the sensor's integration time (lights that blink, blur)
        ctl = sc.sections.get("controller")
        self.control_every = steps(1.0 / getattr(ctl, "rate_hz", c.rate_hz), dt)
        self.compute_delay = steps(getattr(ctl, "compute_delay_s", 0.0), dt)
        self.believed_delay_s = calibration.delay_s(self.compute_delay * dt, self.control_every * dt, self.errors)
        self.plant = None
        self.perception = None             # a task's parts (parts.py); a task that has them sets them
        self.controller = None
        self.context = None                # what the task tells a law (parts.ControlContext)
        self.measurement = None            # the latest from perception
        self.observers: list = [self._observer(spec) for spec in sc.run.observers]
        if recorder is not None:              # a Rerun recorder (viz/) is an observer like the others
            self.observers.append(recorder)
        self.organ: MovingOrgan | None = None
        self.flashers: list = []
        self.last_command = None           # what the controller returned at the last control step
        self._commands: deque = deque()
        self.history = History()
        self.rejected_commands = 0
        faults = sc.sections.get("faults")
        self.faults = FaultInjector(faults, sc.run.seed, self._fault) if faults is not None else None
        self.lights_on = True              # the task's emitters light this exposure (not in a lights-off fault)
        # A measurement older than this (s) is stale: the loop holds the plant still instead of
        # controlling on it (one dropped frame is within: two in a row are not).
        self.stale_after_s = c.latency_s + 2.5 / c.rate_hz
        self.blind_holds = 0
        self.stopped_early = False         # run() ended by its stop() before the duration

    @property
    def t(self) -> float:
        return self.n * self.dt

    def _observer(self, spec: str):
        cls = find_class(spec, "run.observers", self.scenario.source)
        with building("observer", cls):
            return cls()

    def attach(self, observer) -> None:
        """Add an observer (parts.py) to the run; its start(sim) is called at the first step."""
        self.observers.append(observer)

    def close(self) -> None:
        """Close the observers (a recorder writes what it holds), then free PyBullet."""
        for observer in self.observers:
            if hasattr(observer, "close"):
                observer.close()
        self.scene.close()

    @contextlib.contextmanager
    def guarded(self, role: str, part):
        """Blame what the part raises on it: interrupt.PartFailure (its role, class, the time),
        caused by the part's exception. A failure already blamed passes through."""
        try:
            yield
        except PartFailure:
            raise
        except Exception as exc:
            raise PartFailure(role, part, self.t) from exc

    def _fault(self, kind: str, text: str) -> None:
        self._notify("fault", kind, text)

    def encoders(self) -> np.ndarray:
        """The plant's encoders as read now (an injected spike included)."""
        q = self.plant.encoders()
        return q if self.faults is None else self.faults.encoders(q, self.t)

    def _notify(self, hook: str, *args) -> None:
        for observer in self.observers:
            if hasattr(observer, hook):
                with self.guarded("observer", observer):
                    getattr(observer, hook)(self, *args)

    def render(self, wMc: np.ndarray) -> np.ndarray:
        """The camera's RGB image from pose wMc."""
        return self.start_render(wMc)()

    def start_render(self, wMc: np.ndarray):
        """render's image as a function that returns it (Scene.start_render)."""
        c = self.intrinsics
        return self.scene.start_render(column_major(gl_view(wMc)), self.projection, c.width, c.height,
                                       -wMc[:3, 2], self.lighting)

    # --- a world with a phantom ---------------------------------------------------------------
    def load_phantom(self) -> None:
        """The scenario's [phantom] (self.wMo, self.organ_body, self.organ)."""
        self.wMo, self.organ_body, self.organ = load_phantom(self.scene, self.scenario)

    def load_holder_world(self, key: str, tool_frame: str, frame_key: str, camera_on_tool: bool) -> None:
        """The phantom, its distractors and the fulcrum holder of the table `key` as the plant
        (plants/fulcrum.py), and self.model, the holder's kinematics as the controllers believe
        them: placed by the believed trocar frame, with the believed hand-eye transform when the
        camera rides on the tool, the believed tool length when it does not; and
        self.believed_lag_s, the drives' time constant as identified (calibration.py)."""
        self.load_phantom()
        self.add_distractors()
        cfg = getattr(self.scenario, key)
        self.plant = FulcrumPlant(self.scene, self.scenario.source, cfg, key, tool_frame, frame_key,
                                  self.scenario.run.seed)
        tool_length = homogeneous(np.eye(3), [0.0, 0.0, self.errors.tool_length_m])
        self.model = FulcrumHolder(resolve(cfg.urdf), tool_frame, self.plant.wMt @ self.errors.trocar,
                                   self.errors.registration if camera_on_tool else tool_length)
        self.believed_lag_s = calibration.relative(cfg.time_constant_s, self.errors.lag)   # the drives' time constant

    def add_distractors(self) -> None:
        """Highlights, bright patches and flashers on the tissue; their world points (truth) go to
        self.distractor_points."""
        sc = self.scenario
        self.distractor_points = []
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
        """wMc of the camera that takes the frames (truth): the plant's camera by default."""
        return self.plant.camera_pose()

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        """Set the lights for the exposure starting now; returns the ground truth to keep."""
        return {}

    def process(self, frame: Frame) -> None:
        """Vision on a delivered frame: the perception's measurement, which the controller reads
        (and learns from, if it has measure())."""
        self.measurement = self.perception.perceive(frame)
        self.inform_controller()

    def inform_controller(self) -> None:
        """Give the controller the new measurement, if it learns per frame (its measure())."""
        if hasattr(self.controller, "measure"):
            with self.guarded("controller", self.controller):
                self.controller.measure(self.measurement)

    def command(self) -> np.ndarray | None:
        """The plant's command from the latest measurement and the encoders; None: hold still."""
        return self.controller.command(self.t, self.measurement, self.encoders())

    def task_metrics(self) -> dict:
        raise NotImplementedError

    # --- shared ---------------------------------------------------------------------------------
    def project_truth(self, wMc: np.ndarray, wP: np.ndarray | None) -> np.ndarray:
        """Pixel (2,) of a world point, or pixels (n, 2) of points (n, 3), seen by the true camera
        at wMc; nan where absent (None), behind the camera or out of view."""
        return np.full(2, np.nan) if wP is None else self.intrinsics.project_world(wMc, wP)

    def _expose(self) -> None:
        wMc = self.camera_pose()
        for flasher in self.flashers:
            flasher.expose(self.t, self.t + self.exposure_s)
        self.lights_on = self.faults is None or self.faults.lights_on(self.t)
        truth = self.prepare_exposure(wMc)
        truth["wMc"] = wMc
        c = self.scenario.camera
        image = (self.start_render(wMc) if c.blur_samples == 1 and c.readout_s == 0
                 else self._exposed_over_time())
        self.acquisition.expose(self.n, self.t, image, self.encoders(), truth)

    def blur_offsets(self) -> np.ndarray:
        """The times (s, from a row's exposure start) of the renders a frame averages: the middles
        of blur_samples equal parts of the exposure; 0 alone without blur (blur_samples 1)."""
        k = self.scenario.camera.blur_samples
        return (np.arange(k) + 0.5) / k * self.exposure_s if k > 1 else np.zeros(1)

    def row_delays(self) -> list[tuple[np.ndarray, float]]:
        """(rows, delay s) of each band of rows a rolling shutter exposes in turn: row r starts
        readout_s r / height after the frame's first (top) row, a band at its middle row's delay;
        one band of every row at 0 for a global shutter (readout_s 0)."""
        c = self.scenario.camera
        bands = np.array_split(np.arange(c.height), min(c.readout_bands, c.height) if c.readout_s > 0 else 1)
        return [(rows, c.readout_s * (rows[0] + rows[-1]) / 2 / c.height) for rows in bands]

    def _exposed_over_time(self) -> np.ndarray:
        """The frame integrated over its exposure (blur) and its rows' readout (rolling shutter),
        RGB uint8, rounded; the world restored after."""
        c = self.scenario.camera
        moving = self.organ is not None and self.organ.motion is not None
        offsets = self.blur_offsets()
        image = np.zeros((c.height, c.width, 3), np.float32)
        for rows, delay in self.row_delays():
            for s in delay + offsets:
                if moving:
                    self.organ.update(self.organ_body, self.t + s)
                with self.plant.ahead(s):
                    image[rows] += self.render(self.camera_pose())[rows]
        image /= len(offsets)
        if moving:
            self.organ.update(self.organ_body, self.t)
        return np.rint(image).astype(np.uint8)

    def _deliver(self, frame: Frame) -> None:
        self.history.frame_t.append(frame.t)
        self.history.wMc.append(frame.truth["wMc"])
        with self.guarded("perception", self.perception if self.perception is not None else self):
            self.process(frame)
        self._notify("frame", frame, self.measurement)

    def _control(self) -> None:
        m = self.measurement
        if m is not None and self.t - m.t > self.stale_after_s + 1e-9:   # blind: hold still
            command = None
            self.blind_holds += 1
        else:
            with self.guarded("controller", self.controller):
                command = self.command()
                if command is not None and np.shape(command) != (self.plant.inputs,):
                    raise BrokenContract(f"returned a command of shape {np.shape(command)}: expected None or "
                                         f"{self.plant.inputs} numbers, the inputs of its plant ({type(self.plant).__name__})")
        if command is not None and not np.all(np.isfinite(command)):  # never let a NaN reach the plant
            command = None
            self.rejected_commands += 1
        self.last_command = command
        late = 0 if self.faults is None else steps(self.faults.overrun_s(self.t), self.dt)
        self._commands.append((self.n + self.compute_delay + late, command))

    def _actuate(self) -> None:
        while self._commands and self._commands[0][0] <= self.n:
            self.plant.command(self._commands.popleft()[1])

    def step(self) -> None:
        """Advance one physics step (see the module docstring)."""
        if self.n == 0:
            self._notify("start")
        if self.organ is not None and self.organ.motion is not None:
            self.organ.update(self.organ_body, self.t)
        self._actuate()
        if self.n % self.camera_every == 0:
            self._expose()
        for frame in self.acquisition.delivered(self.n):
            frame = frame if self.faults is None else self.faults.frame(frame)
            if frame is not None:        # None: dropped
                self._deliver(frame)
        control_step = self.n % self.control_every == 0
        if control_step:
            self._control()
            self._actuate()
        if self.faults is not None and hasattr(self.plant, "drive_speed"):
            self.plant.drive_speed = self.faults.drive_speed(self.t, self.dt)
        self.plant.advance(self.dt)
        self.n += 1
        if control_step:  # the state reached at the end of this step, stamped with its time
            self.history.q.append(self.plant.encoders())
            self._notify("state")

    def run(self, duration: float | None = None, progress=None, stop=None) -> dict:
        """Step for duration seconds (the scenario's by default), or until stop() asks to end
        (interrupt.StopRequests: self.stopped_early says so); returns the metrics so far. A part
        that raises ends the run with interrupt.PartFailure, the metrics so far in it."""
        n_steps = steps(duration if duration is not None else self.scenario.run.duration_s, self.dt)
        start = time.perf_counter()
        try:
            self.stopped_early = run_steps(self.step, n_steps, progress, stop) < n_steps
        except PartFailure as failure:
            with contextlib.suppress(Exception):     # what can be computed of the state the part left
                failure.metrics = self.metrics(time.perf_counter() - start)
            raise
        return self.metrics(time.perf_counter() - start)

    def metrics(self, wall_time_s: float) -> dict:
        """The task's metrics (its Task.metrics), None where undefined."""
        sim_time = self.t
        common = {"fulcrum_error_max_m": getattr(self.plant, "fulcrum_max", None),
                  "joint_limit_violations": getattr(self.plant, "joint_limit_violations", None),
                  "velocity_limit_violations": getattr(self.plant, "velocity_limit_violations", None),
                  "rejected_commands": self.rejected_commands, "frames": len(self.history.frame_t),
                  "sim_time_s": sim_time, "wall_time_s": wall_time_s,
                  "realtime_factor": sim_time / wall_time_s if wall_time_s > 0 else None,
                  "renderer": self.scene.renderer,
                  "blind_holds": self.blind_holds, **(self.faults.metrics() if self.faults is not None else {})}
        names = self.scenario.metrics
        out = {k: v for k, v in common.items() if k in names}   # those the task reports
        out.update(self.task_metrics())
        for observer in self.observers:   # metrics of their own, declared in their METRICS
            if hasattr(observer, "metrics"):
                names += tuple(n for n in getattr(observer, "METRICS", ()) if n not in names)
                with self.guarded("observer", observer):
                    out.update(observer.metrics(self))
        return reported(out, names)
