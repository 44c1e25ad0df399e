"""Recording of the endoscope task: the endoscope's shape in 3D (PyBullet's link origins along the
chain) and its camera, the tip image with the tracked patch (and the target's true pixel,
labelled truth), the motors' setpoints, the backlash's output and its band (output +- b/2: the
motor may move within it without moving the cables), and the residual (truth) per breathing
period; the breathing organ's pose. world/... in metres (z up), the image in pixels, plots/... on
the sim_time timeline.
"""
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.viz.recording import TIMELINE, Recording, scene_blueprint, series_colors, tint

IMAGE = "world/camera/image"
MEASURED, TRUE, SHAPE = [255, 140, 0], [200, 200, 200], [60, 60, 70]


class EndoscopeRecorder(Recording):
    def blueprint(self) -> rrb.Blueprint:
        return scene_blueprint("Tip camera", IMAGE, [
            rrb.TimeSeriesView(name="Motors and backlash band (rad)", origin="plots/motors"),
            rrb.TimeSeriesView(name="Image error (px)", origin="plots/error"),
            rrb.TimeSeriesView(name="RMS residual per breathing period (px, truth)", origin="plots/period_residual"),
        ], holder=False)

    def start(self, task) -> None:
        rec, sc = self.rec, task.scenario
        self.open(sc)
        self.phantom(sc.phantom, task.wMo)
        self.pinhole(IMAGE, task.intrinsics)
        names = [f"motor {i} {what}" for i in (1, 2) for what in ("setpoint", "backlash output", "band -", "band +")]
        # per motor one hue: the setpoint darker, the output itself, the band's edges lighter
        colors = [shade for c in series_colors(2)
                  for shade in ([int(0.6 * v) for v in c], c, tint(c, 0.5), tint(c, 0.6))]
        rec.log("plots/motors", rr.SeriesLines(names=names, colors=colors), static=True)
        u, v = series_colors(2)
        rec.log("plots/error", rr.SeriesLines(names=["u measured", "v measured", "u true (truth)", "v true (truth)"],
                                              colors=[u, v, tint(u, 0.55), tint(v, 0.55)]), static=True)
        rec.log("plots/period_residual", rr.SeriesPoints(names="per period", marker_sizes=4.0, colors=[u]),
                static=True)
        mo = sc.motion
        self._period, self._next = 1.0 / mo.breathing_hz, mo.start_s + mo.ramp_s + 1.0 / mo.breathing_hz
        self._squares: list = []

    def frame(self, task, frame, measurement) -> None:
        """Per delivered frame, at its exposure: camera pose, image, patch, errors (measured and true)."""
        match = measurement.detail
        rec, t = self.rec, frame.step * task.dt
        rec.set_time(TIMELINE, duration=t)
        self.camera("world/camera", frame.truth["wMc"])
        self.image(IMAGE, t, frame.image)
        half = task.patch.template_px / 2
        if match.uv is None:
            rec.log(f"{IMAGE}/patch", rr.Clear(recursive=False))
        else:
            rec.log(f"{IMAGE}/patch", rr.Boxes2D(mins=[match.uv - half + 0.5], sizes=[[2 * half, 2 * half]],
                                                 colors=[MEASURED], labels=f"patch (score {match.score:.2f})"))
        true = task.true_px[-1]
        rec.log(f"{IMAGE}/target", rr.Points2D([true], radii=1.5, colors=[TRUE], labels="target (truth)"))
        measured = match.uv if match.uv is not None else np.full(2, np.nan)
        rec.log("plots/error", rr.Scalars(np.concatenate([measured, true]) - np.tile(task.desired_px, 2)))
        if t >= self._next - self._period:
            self._squares.append(float(np.sum((true - task.desired_px) ** 2)))
        if t >= self._next and self._squares:
            rec.log("plots/period_residual", rr.Scalars(float(np.sqrt(np.mean(self._squares)))))
            self._next, self._squares = self._next + self._period, []

    def state(self, task) -> None:
        """Per physics step: the shape (link origins), motors, backlash output and band; the organ's
        pose (at most ORGAN_HZ)."""
        rec = self.rec
        self.organ_pose(task.t, task.organ.pose(task.t))
        rec.set_time(TIMELINE, duration=task.t)
        points = [task.scene.link_frame(task.plant.robot, j)[0] for j in sorted(task.plant.links.values())]
        rec.log("world/endoscope", rr.LineStrips3D([[task.plant.wMb[:3, 3], *points]], radii=0.0045, colors=[SHAPE]))
        y, half = task.plant.drive.backlash.output, task.plant.params.backlash / 2
        rec.log("plots/motors", rr.Scalars([v for i in range(2) for v in (task.plant.motors[i], y[i], y[i] - half,
                                                                           y[i] + half)]))
