"""Rerun recording of a run: what every task logs (scene, camera, joints, fulcrum), on the sim clock.

Written with its own RecordingStream (so two simulations can record in one process) straight
to an .rrd file, with the task's blueprint so the viewer opens on a useful layout. Camera images
are JPEG-compressed and logged at record_image_hz. Entities: world/... in metres (z up),
world/<camera>/image/... in pixels, plots/... Overlays from ground truth say so in their label.
Task recorders (viz/centering.py, viz/krupa.py, ...) add their own entities.

The rows a file holds depend on the simulation only, not on how fast the machine ran it (no
wall-clock log_time timeline is written); their chunks are cut by count and size (BATCHER) and by
a flush every FLUSH_S of wall time, so that a run killed outright keeps all but its last second. Nothing is logged static on an entity that also changes over time (static
data would hide it in the viewer): the organ's pose and the events are logged at sim_time 0.
"""
import threading
from datetime import timedelta
from pathlib import Path

import cv2
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.fields import resolve
from surgisim.kinematics.rcm import JOINTS
from surgisim.world.phantom import load_obj

TIMELINE = "sim_time"
JPEG_QUALITY = 80
ORGAN_HZ = 25.0           # the organ's pose in 3D, in simulated time (its motion is breathing, a heartbeat)
FULCRUM_FLOOR_M = 1e-9    # fulcrum errors below this are float rounding (the holder's axes meet at the trocar)

#: Chunks cut by rows and bytes, and by the flush every FLUSH_S (Rerun's default cuts every 200 ms
#: of wall time: a loaded machine wrote many more, smaller chunks of the same run). The thresholds
#: are the viewer's own compaction limits (4096 rows, 384 KiB), so it has little to merge on load.
BATCHER = dict(flush_tick=timedelta(days=365), flush_num_rows=4096, flush_num_bytes=384 * 1024)

#: What is logged reaches the file at least this often (s, wall time), so that a run killed
#: outright (SIGKILL: the out-of-memory killer, a cluster's pre-emption) loses at most the last
#: FLUSH_S of it: a flush ends the chunks being batched, whatever their rows and bytes.
FLUSH_S = 1.0

#: Series colours (Tableau 10): a plot's series each get their own, in this order.
PALETTE = ([31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75],
           [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207])


def series_colors(n: int) -> list:
    """n distinct colours, one per series of a plot."""
    if n > len(PALETTE):
        raise ValueError(f"{n} series: the palette has {len(PALETTE)} colours")
    return [list(c) for c in PALETTE[:n]]


def tint(color, amount: float) -> list:
    """The colour blended towards white by amount (0: itself, 1: white)."""
    return [int(round(c + amount * (255 - c))) for c in color]


def common_plots() -> rrb.Vertical:
    """Joint and fulcrum plots, shared by the tasks' blueprints."""
    return rrb.Vertical(
        rrb.TimeSeriesView(name="Joint positions", origin="plots/joints/q"),
        rrb.TimeSeriesView(name="Joint rates", origin="plots/joints/qdot"),
        rrb.TimeSeriesView(name="Fulcrum error (µm)", origin="plots/fulcrum_error"),
    )


def scene_blueprint(camera_name: str, image: str, plots: list, holder: bool = True) -> rrb.Blueprint:
    """The layout of a scene task with one camera: the 3D scene, the camera's image, and the
    task's plots (TimeSeriesViews), above the joint and fulcrum plots when a fulcrum holder moves
    the camera or the instrument."""
    column = rrb.Vertical(*plots, common_plots(), row_shares=[1] * len(plots) + [3]) if holder else rrb.Vertical(*plots)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="Scene", origin="world"),
            rrb.Spatial2DView(name=camera_name, origin=image),
            column,
            column_shares=[2, 2, 1],
        ),
        collapse_panels=True,
    )


def _log_mesh(rec: rr.RecordingStream, entity: str, obj: Path, texture: Path, wMo: np.ndarray, static: bool) -> None:
    """The mesh (static) posed by wMo: static, or at the current time for a body that moves later
    (a static pose would hide the poses logged over time)."""
    mesh = load_obj(obj, texture)
    rec.log(entity, rr.Transform3D(translation=wMo[:3, 3], mat3x3=wMo[:3, :3]), static=static)
    # OBJ's v runs up from the texture's bottom row; Rerun's runs down from its top row.
    rec.log(entity, rr.Mesh3D(vertex_positions=mesh.vertices, triangle_indices=mesh.triangles,
                              vertex_texcoords=np.column_stack([mesh.uv[:, 0], 1.0 - mesh.uv[:, 1]]),
                              albedo_texture=mesh.texture), static=True)


class Recording:
    """A recording file with the task's blueprint, and the helpers task recorders use. The hooks a
    simulation calls are the task recorder's: start (static content), frame (per delivered frame),
    state (per control step)."""

    def __init__(self, path: Path, image_hz: float):
        self.path = Path(path)
        self.image_period = 1.0 / image_hz
        self._next_image_t: dict[str, float] = {}
        self._next_organ_t, self._organ_logged = 0.0, None
        self.rec = rr.RecordingStream("surgisim", batcher_config=rr.ChunkBatcherConfig(**BATCHER))
        self.rec.set_log_time_enabled(False)   # wall-clock stamps: only sim_time is meaningful
        self._closing = threading.Event()
        self._flusher = threading.Thread(target=self._flush_every, args=(FLUSH_S,), daemon=True)

    def blueprint(self) -> rrb.Blueprint:
        raise NotImplementedError

    def open(self, scenario) -> None:
        """Start writing the file, with the blueprint and the scenario's description, the time at
        sim_time 0 (what start() logs over time is at 0)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec.save(str(self.path), default_blueprint=self.blueprint())
        self._flusher.start()
        self.rec.set_time(TIMELINE, duration=0.0)
        self.event(f"scenario {scenario.name}: {scenario.description}")

    def event(self, text: str, level=rr.TextLogLevel.INFO) -> None:
        """A line of the events log at the current time (never static: a second static line would
        replace the first)."""
        self.rec.log("events", rr.TextLog(text, level=level))

    def fault(self, sim, kind: str, text: str) -> None:
        """An injected fault (faults.py), as a warning in the events log at the time it struck."""
        self.rec.set_time(TIMELINE, duration=sim.t)
        self.event(f"fault ({kind}): {text}", level=rr.TextLogLevel.WARN)

    def phantom(self, phantom, wMo: np.ndarray) -> None:
        """The world's axes (z up) and the organ and cavity meshes of a [phantom] table, posed by wMo:
        the cavity's pose static, the organ's at the current time (organ_pose moves it)."""
        rec = self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _log_mesh(rec, "world/organ", resolve(phantom.organ_mesh), resolve(phantom.organ_texture), wMo, static=False)
        self._organ_logged = np.array(wMo)
        _log_mesh(rec, "world/cavity", resolve(phantom.cavity_mesh), resolve(phantom.cavity_texture), wMo,
                  static=True)

    def organ_pose(self, t: float, wMo: np.ndarray) -> None:
        """The organ's pose wMo at time t: at most ORGAN_HZ (simulated time), when it has moved."""
        if t + 1e-9 < self._next_organ_t:
            return
        if self._organ_logged is not None and np.array_equal(wMo, self._organ_logged):
            return
        self._next_organ_t, self._organ_logged = t + 1.0 / ORGAN_HZ, np.array(wMo)
        self.rec.set_time(TIMELINE, duration=t)
        self.rec.log("world/organ", rr.Transform3D(translation=wMo[:3, 3], mat3x3=wMo[:3, :3]))

    def pinhole(self, entity: str, K, plane_distance: float = 0.02) -> None:
        """Static intrinsics K (camera.model.Intrinsics) of a camera image entity (its frustum in 3D)."""
        self.rec.log(entity, rr.Pinhole(image_from_camera=K.K, width=K.width, height=K.height,
                                        camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=plane_distance),
                     static=True)

    def camera(self, entity: str, wMc: np.ndarray) -> None:
        self.rec.log(entity, rr.Transform3D(translation=wMc[:3, 3], mat3x3=wMc[:3, :3]))

    def image(self, entity: str, t: float, rgb: np.ndarray) -> None:
        """JPEG image, at most record_image_hz per entity."""
        if t + 1e-9 < self._next_image_t.get(entity, 0.0):
            return
        self._next_image_t[entity] = t + self.image_period
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        self.rec.log(entity, rr.EncodedImage(contents=jpeg.tobytes(), media_type=rr.MediaType.JPEG))

    def _flush_every(self, period_s: float) -> None:
        """Until closing, write what is logged to the file every period_s of wall time."""
        while not self._closing.wait(period_s):
            self.rec.flush()

    def close(self) -> None:
        """Write what is buffered and close the file (again: nothing)."""
        if self.rec is not None:
            self._closing.set()
            if self._flusher.is_alive():
                self._flusher.join()
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None


class SceneRecording(Recording):
    """A task in the PyBullet world on a fulcrum holder (runner.Loop): the organ, the cavity, the
    trocar, the shaft, joint and fulcrum plots."""

    def start(self, sim) -> None:
        """Open the file and log what does not change: meshes, trocar, joint plot styles."""
        rec, sc = self.rec, sim.scenario
        self.open(sc)
        self.phantom(sc.phantom, sim.wMo)
        rec.log("world/trocar", rr.Points3D([sim.plant.wMt[:3, 3]], radii=0.004, colors=[90, 90, 110], labels="trocar"),
                static=True)
        joints = series_colors(len(JOINTS))   # a joint has the same colour in both plots
        rec.log("plots/joints/q", rr.SeriesLines(names=[f"{j} (rad|m)" for j in JOINTS], colors=joints), static=True)
        rec.log("plots/joints/qdot", rr.SeriesLines(names=[f"{j} rate" for j in JOINTS], colors=joints), static=True)
        rec.log("plots/fulcrum_error", rr.SeriesLines(names=f"trocar to shaft axis (µm; 0 below "
                                                            f"{FULCRUM_FLOOR_M * 1e9:g} nm: rounding)",
                                                      colors=[PALETTE[3]]), static=True)

    def state(self, sim) -> None:
        """Per control step: joints (rad, m), joint rates, fulcrum error (µm), the holder's shaft.

        The holder's axes all pass through the trocar, so its fulcrum error is float rounding
        (about 1e-17 m), which a plot in metres drew as spikes: below FULCRUM_FLOOR_M it is drawn
        as 0, above it (a holder that does leave the fulcrum) as it is."""
        rec = self.rec
        rec.set_time(TIMELINE, duration=sim.t)
        rec.log("plots/joints/q", rr.Scalars(sim.plant.q))
        rec.log("plots/joints/qdot", rr.Scalars(sim.plant.qdot))
        error = float(sim.plant.fulcrum_now)
        rec.log("plots/fulcrum_error", rr.Scalars(1e6 * error if error >= FULCRUM_FLOOR_M else 0.0))
        tip, R = sim.scene.link_frame(sim.plant.robot, sim.plant.shaft_link)
        rec.log("world/shaft", rr.LineStrips3D([[tip - 0.25 * R[:, 2], tip]], radii=0.003, colors=[180, 180, 190]))
