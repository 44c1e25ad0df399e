"""Recording of the berry task: the camera image with the measured bounding box, the axis Delta
and the object's projection on it (and the true ones, labelled truth), the object and the
camera's path in 3D, the centre error (px) and the size error (L_L / L* - 1), the twist.

Image overlays are in pixels; world/... in metres (z up); plots/... on the sim_time timeline
(frames at their exposure time, twists at their control step).
"""
import math

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.viz.recording import TIMELINE, Recording, scene_blueprint, series_colors

IMAGE = "world/camera/image"
MEASURED, TRUE, DESIRED, AXIS = [255, 140, 0], [200, 200, 200], [0, 160, 255], [255, 230, 0]


class BerryRecorder(Recording):
    def blueprint(self) -> rrb.Blueprint:
        return scene_blueprint("Camera", IMAGE, [
            rrb.TimeSeriesView(name="Centre error (px)", origin="plots/centre_error"),
            rrb.TimeSeriesView(name="Size error (L / L* - 1)", origin="plots/size_error"),
            rrb.TimeSeriesView(name="Camera twist", origin="plots/twist"),
        ], holder=False)

    def start(self, task) -> None:
        """Static content: meshes, the object, intrinsics, the desired segment, plot styles."""
        rec, sc = self.rec, task.scenario
        self.open(sc)
        self.phantom(sc.phantom, task.wMo)
        rec.log("world/object", rr.Ellipsoids3D(centers=[task.object.centre], half_sizes=[task.object.semi_axes],
                                                colors=[np.multiply(sc.object.rgb, 255).astype(int)],
                                                fill_mode="solid"), static=True)
        self.pinhole(IMAGE, task.intrinsics)
        half = task.L_star / 2
        rec.log(f"{IMAGE}/desired", rr.LineStrips2D([self._on_axis(task, [-half, half])], radii=1.5,
                                                    colors=[DESIRED], labels="L* on Delta"), static=True)
        K, u = task.intrinsics, np.abs([math.cos(task.beta), math.sin(task.beta)])
        reach = min(K.cx / (K.fx * u[0]) if u[0] > 1e-9 else math.inf,   # Delta to the image border
                    K.cy / (K.fy * u[1]) if u[1] > 1e-9 else math.inf)
        rec.log(f"{IMAGE}/delta", rr.LineStrips2D([self._on_axis(task, [-reach, reach])], radii=0.5, colors=[AXIS],
                                                  labels=f"Delta (beta {math.degrees(task.beta):.0f} deg)"),
                static=True)
        for plot in ("centre_error", "size_error"):
            rec.log(f"plots/{plot}/measured", rr.SeriesLines(names="measured", colors=[MEASURED]), static=True)
            rec.log(f"plots/{plot}/true", rr.SeriesLines(names="true (truth)", colors=[TRUE]), static=True)
        rec.log("plots/twist", rr.SeriesLines(names=["v_x m/s", "v_y m/s", "v_z m/s", "w_x rad/s", "w_y rad/s",
                                                     "w_z rad/s"], colors=series_colors(6)), static=True)
        self._path: list = []
        self._status = None
        self._travelling = False

    def _on_axis(self, task, ts) -> np.ndarray:
        """Pixels of the points t (cos beta, sin beta) (normalized) on Delta, through the image centre."""
        K, u = task.intrinsics, np.array([math.cos(task.beta), math.sin(task.beta)])
        return np.array([[K.fx * t * u[0] + K.cx, K.fy * t * u[1] + K.cy] for t in ts])

    def _box(self, task, x0, x1, y0, y1) -> dict:
        """Boxes2D arguments (px) of the normalized box [x0, x1] x [y0, y1]."""
        K = task.intrinsics
        return dict(mins=[[K.fx * x0 + K.cx, K.fy * y0 + K.cy]], sizes=[[K.fx * (x1 - x0), K.fy * (y1 - y0)]])

    def frame(self, task, frame, measurement) -> None:
        """Per delivered frame, at its exposure: camera pose, image, boxes and segments, errors."""
        detection = measurement.detail
        rec, K = self.rec, task.intrinsics
        t = frame.step * task.dt
        rec.set_time(TIMELINE, duration=t)
        wMc = frame.truth["wMc"]
        self.camera("world/camera", wMc)
        self._path.append(wMc[:3, 3])
        rec.log("world/camera_path", rr.LineStrips3D([self._path], radii=0.0005, colors=[MEASURED]))
        self.image(IMAGE, t, frame.image)

        (x0, x1), (y0, y1), (t0, t1) = task.object.image_extents(np.linalg.inv(wMc), (0.0, math.pi / 2, task.beta))
        rec.log(f"{IMAGE}/true_box", rr.Boxes2D(**self._box(task, x0, x1, y0, y1), colors=[TRUE],
                                                labels="true box (truth)"))
        true_s = frame.truth["s"]
        self._errors("true", K, true_s, task.L_star)
        box = detection.box
        if box is None:
            rec.log(f"{IMAGE}/box", rr.Clear(recursive=False))
            rec.log(f"{IMAGE}/segment", rr.Clear(recursive=False))
        else:
            e = box.extremes
            rec.log(f"{IMAGE}/box", rr.Boxes2D(**self._box(task, e[0, 0], e[1, 0], e[2, 1], e[3, 1]),
                                               colors=[MEASURED], labels="measured box"))
            u = np.array([math.cos(box.beta), math.sin(box.beta)])
            rec.log(f"{IMAGE}/segment", rr.LineStrips2D([self._on_axis(task, [e[4] @ u, e[5] @ u])], radii=2.5,
                                                        colors=[MEASURED], labels="L_L: projection on Delta"))
            self._errors("measured", K, box.value, task.L_star)
        if detection.status != self._status:
            level = rr.TextLogLevel.INFO if detection.status == "found" else rr.TextLogLevel.WARN
            rec.log("events", rr.TextLog(f"object {detection.status}", level=level))
            self._status = detection.status

    def _errors(self, which: str, K, s: np.ndarray, L_star: float) -> None:
        self.rec.log(f"plots/centre_error/{which}", rr.Scalars(float(np.hypot(K.fx * s[0], K.fy * s[1]))))
        self.rec.log(f"plots/size_error/{which}", rr.Scalars(float(s[2] / L_star - 1.0)))

    def state(self, task) -> None:
        """Per control step: the twist commanded (camera frame), and when travel starts."""
        rec = self.rec
        rec.set_time(TIMELINE, duration=task.t)
        rec.log("plots/twist", rr.Scalars(task.plant.twist))
        if task.travelling and not self._travelling:
            rec.log("events", rr.TextLog("navigation on: travelling around the object"))
            self._travelling = True
