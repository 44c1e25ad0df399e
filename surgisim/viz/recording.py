"""Rerun recording of a run: 3D scene, camera images with features, plots, on the sim clock.

Written with its own RecordingStream (so two simulations can record in one process) straight
to an .rrd file, with a blueprint so the viewer opens on a useful layout. Camera images are
JPEG-compressed and logged at record_image_hz; everything else at the control rate or per
frame. Entities: world/... in metres (z up), world/camera/image/... in pixels, plots/...
Overlays that come from ground truth (true spot, camera pose) are labelled as truth.
"""
from pathlib import Path

import cv2
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.kinematics.rcm import JOINTS
from surgisim.scenario import resolve
from surgisim.world.phantom import load_obj

TIMELINE = "sim_time"
JPEG_QUALITY = 80


def blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="Scene", origin="world"),
            rrb.Spatial2DView(name="Scope camera", origin="world/camera/image"),
            rrb.Vertical(
                rrb.TimeSeriesView(name="Feature error (px)", origin="plots/feature_error"),
                rrb.TimeSeriesView(name="Joint positions", origin="plots/joints/q"),
                rrb.TimeSeriesView(name="Joint rates", origin="plots/joints/qdot"),
                rrb.TimeSeriesView(name="Fulcrum error (m)", origin="plots/fulcrum_error"),
            ),
            column_shares=[2, 2, 1],
        ),
        collapse_panels=True,
    )


def _log_mesh(rec: rr.RecordingStream, entity: str, obj: Path, texture: Path, wMo: np.ndarray) -> None:
    mesh = load_obj(obj, texture)
    rec.log(entity, rr.Transform3D(translation=wMo[:3, 3], mat3x3=wMo[:3, :3]), static=True)
    # OBJ's v runs up from the texture's bottom row; Rerun's runs down from its top row.
    rec.log(entity, rr.Mesh3D(vertex_positions=mesh.vertices, triangle_indices=mesh.triangles,
                              vertex_texcoords=np.column_stack([mesh.uv[:, 0], 1.0 - mesh.uv[:, 1]]),
                              albedo_texture=mesh.texture), static=True)


class Recorder:
    """Hooks the simulation calls: start (static scene), frame (per processed frame), state."""

    def __init__(self, path: Path, image_hz: float):
        self.path = Path(path)
        self.image_period = 1.0 / image_hz
        self._next_image_t = 0.0
        self._last_status = None
        self.rec = rr.RecordingStream("surgisim")

    def start(self, sim) -> None:
        """Open the file and log what does not change: meshes, trocar, intrinsics, styles."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        rec, sc = self.rec, sim.scenario
        rec.save(str(self.path), default_blueprint=blueprint())
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _log_mesh(rec, "world/organ", resolve(sc.phantom.organ_mesh), resolve(sc.phantom.organ_texture), sim.wMo)
        _log_mesh(rec, "world/cavity", resolve(sc.phantom.cavity_mesh), resolve(sc.phantom.cavity_texture), sim.wMo)
        rec.log("world/trocar", rr.Points3D([sim.wMt[:3, 3]], radii=0.004, colors=[90, 90, 110], labels="trocar"),
                static=True)
        rec.log("world/laser/origin", rr.Points3D([sim.laser.origin], radii=0.003, colors=[0, 200, 0]), static=True)
        K = sim.intrinsics
        rec.log("world/camera/image", rr.Pinhole(image_from_camera=K.K, width=K.width, height=K.height,
                                                 camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.02),
                static=True)
        rec.log("world/camera/image/desired", rr.Points2D([sim.desired_px], radii=4, colors=[0, 160, 255],
                                                          labels="desired"), static=True)
        rec.log("plots/feature_error/measured", rr.SeriesLines(names="measured |s - s*|", colors=[255, 120, 0]),
                static=True)
        rec.log("plots/feature_error/true", rr.SeriesLines(names="true |s - s*| (truth)", colors=[120, 120, 120]),
                static=True)
        rec.log("plots/joints/q", rr.SeriesLines(names=[f"{j} (rad|m)" for j in JOINTS]), static=True)
        rec.log("plots/joints/qdot", rr.SeriesLines(names=[f"{j} rate" for j in JOINTS]), static=True)
        rec.log("plots/fulcrum_error", rr.SeriesLines(names="trocar to shaft axis (m)"), static=True)
        rec.log("events", rr.TextLog(f"scenario {sc.name}: {sc.description}"), static=True)

    def frame(self, sim, frame, detection) -> None:
        """Per processed frame, at its exposure time: camera pose, image, features, errors."""
        rec = self.rec
        t = frame.step * sim.dt
        rec.set_time(TIMELINE, duration=t)
        wMc = frame.truth["wMc"]
        rec.log("world/camera", rr.Transform3D(translation=wMc[:3, 3], mat3x3=wMc[:3, :3]))
        if t + 1e-9 >= self._next_image_t:
            self._next_image_t = t + self.image_period
            ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR),
                                    [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            rec.log("world/camera/image", rr.EncodedImage(contents=jpeg.tobytes(), media_type=rr.MediaType.JPEG))
        spot = detection.spot
        rec.log("world/camera/image/detected",
                rr.Points2D([spot.uv] if spot else [], radii=3, colors=[255, 60, 0], labels="detected"))
        rec.log("world/camera/image/rejected",
                rr.Points2D([b.uv for b in detection.rejected], radii=2, colors=[255, 255, 0],
                            labels=[f"rejected: area {b.area}, elong. {b.elongation:.1f}" for b in detection.rejected]))
        true_px = frame.truth["spot_px"]
        if not np.isnan(true_px[0]):
            rec.log("plots/feature_error/true", rr.Scalars(float(np.linalg.norm(true_px - sim.desired_px))))
        if spot is not None:
            rec.log("plots/feature_error/measured", rr.Scalars(float(np.linalg.norm(spot.uv - sim.desired_px))))
        laser = sim.laser
        if laser.spot is not None:
            rec.log("world/laser/ray", rr.LineStrips3D([[laser.origin, laser.spot.point]], radii=0.0004,
                                                       colors=[0, 255, 0]))
            rec.log("world/laser/spot", rr.Points3D([laser.spot.point], radii=0.0015, colors=[180, 255, 180]))
        else:
            rec.log("world/laser/ray", rr.Clear(recursive=False))
            rec.log("world/laser/spot", rr.Clear(recursive=False))
        if detection.status != self._last_status:
            level = rr.TextLogLevel.INFO if detection.status == "found" else rr.TextLogLevel.WARN
            rec.log("events", rr.TextLog(f"spot {detection.status}", level=level))
            self._last_status = detection.status

    def state(self, sim) -> None:
        """Per control step: joints (rad, m), joint rates, fulcrum error, the scope's shaft."""
        rec = self.rec
        rec.set_time(TIMELINE, duration=sim.t)
        rec.log("plots/joints/q", rr.Scalars(sim.q))
        rec.log("plots/joints/qdot", rr.Scalars(sim.qdot))
        rec.log("plots/fulcrum_error", rr.Scalars(sim.fulcrum_now))
        tip, R = sim.scene.link_frame(sim.robot, sim.shaft_link)
        rec.log("world/scope", rr.LineStrips3D([[tip - 0.25 * R[:, 2], tip]], radii=0.005, colors=[180, 180, 190]))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
