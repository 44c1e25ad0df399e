"""Recording of Krupa's instrument task: laser frames and LED frames side by side with their
detections and rejected blobs, the stage, the spot-centre error, the depth estimate against the
truth, J_w estimated against the true one and the stability margin min eig sym(J Jhat^-1), the
lights' levels in each exposure, the beams in 3D."""
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.control.krupa import STAGES
from surgisim.viz.recording import TIMELINE, SceneRecording, common_plots, series_colors

GROUP_COLOURS = {"laser": [0, 255, 120], "led": [255, 220, 0]}


def _image(group: str) -> str:
    return f"world/camera/{group}"


class KrupaRecorder(SceneRecording):
    def blueprint(self) -> rrb.Blueprint:
        return rrb.Blueprint(
            rrb.Horizontal(
                rrb.Vertical(rrb.Spatial3DView(name="Scene", origin="world"),
                             rrb.TextLogView(name="Events", origin="events"), row_shares=[3, 1]),
                rrb.Vertical(rrb.Spatial2DView(name="Laser frames", origin=_image("laser")),
                             rrb.Spatial2DView(name="LED frames", origin=_image("led"))),
                rrb.Vertical(
                    rrb.TimeSeriesView(name="Stage", origin="plots/stage"),
                    rrb.TimeSeriesView(name="Spot centre error (px)", origin="plots/centre_error"),
                    rrb.TimeSeriesView(name="Depth (m)", origin="plots/depth"),
                    rrb.TimeSeriesView(name="J_w (px/rad)", origin="plots/jw"),
                    rrb.TimeSeriesView(name="Stability margin", origin="plots/stability"),
                    rrb.TimeSeriesView(name="Light levels", origin="plots/lights"),
                    *self.task_plots(),
                    common_plots(),
                ),
                column_shares=[2, 2, 1],
            ),
            collapse_panels=True,
        )

    def task_plots(self) -> list:
        """Views a task built on Krupa's adds to the last column."""
        return []

    def start(self, sim) -> None:
        super().start(sim)
        rec = self.rec
        rec.log("world/camera", rr.Transform3D(translation=sim.wMc[:3, 3], mat3x3=sim.wMc[:3, :3]), static=True)
        for group in GROUP_COLOURS:
            self.pinhole(_image(group), sim.intrinsics)
            rec.log(f"{_image(group)}/desired", rr.Points2D([sim.desired_px], radii=4, colors=[0, 160, 255],
                                                            labels="desired"), static=True)
        rec.log("plots/stage", rr.SeriesLines(names="stage (0 identify, 1 retrieve, 2 position)"), static=True)
        rec.log("plots/centre_error/measured", rr.SeriesLines(names="measured", colors=[255, 120, 0]), static=True)
        rec.log("plots/centre_error/true", rr.SeriesLines(names="true (truth)", colors=[120, 120, 120]), static=True)
        rec.log("plots/depth/estimate", rr.SeriesLines(names="cross-ratio estimate", colors=[255, 120, 0]), static=True)
        rec.log("plots/depth/true", rr.SeriesLines(names="true (truth)", colors=[120, 120, 120]), static=True)
        rec.log("plots/depth/target", rr.SeriesLines(names="target", colors=[0, 160, 255]), static=True)
        jw = series_colors(4)   # an entry's estimate (points) and truth (line) in one colour
        rec.log("plots/jw/estimate", rr.SeriesPoints(names=["J11", "J12", "J21", "J22"], colors=jw), static=True)
        rec.log("plots/jw/true", rr.SeriesLines(names=["J11 (truth)", "J12 (truth)", "J21 (truth)", "J22 (truth)"],
                                                colors=jw), static=True)
        rec.log("plots/stability", rr.SeriesLines(names="min eig sym(J Jhat^-1) (truth; > 0 converges)"),
                static=True)
        rec.log("plots/lights/laser", rr.SeriesLines(names="laser level", colors=GROUP_COLOURS["laser"]), static=True)
        rec.log("plots/lights/led", rr.SeriesLines(names="LED level", colors=GROUP_COLOURS["led"]), static=True)
        self._stage = None
        self._jw_logged = False
        self._margins = 0

    def frame(self, sim, frame, measurement) -> None:
        detection = measurement.detail
        rec, record = self.rec, sim.frames[-1]
        t = record["t"]
        rec.set_time(TIMELINE, duration=t)
        entity = _image(detection.group)
        self.image(entity, t, frame.image)
        features = [] if detection.features is None else detection.features
        rec.log(f"{entity}/detected", rr.Points2D(features, radii=3, colors=GROUP_COLOURS[detection.group],
                                                  labels=[f"{detection.group} {i}" for i in range(len(features))]))
        rec.log(f"{entity}/rejected", rr.Points2D([b.uv for b in detection.rejected], radii=2, colors=[255, 0, 255],
                                                  labels=[f"rejected: area {b.area}, elong. {b.elongation:.1f}"
                                                          for b in detection.rejected]))
        truth = record["truth"]
        if record["stage"] != self._stage:
            self._stage = record["stage"]
            rec.log("events", rr.TextLog(f"stage: {self._stage}"))
        rec.log("plots/stage", rr.Scalars(STAGES.index(record["stage"])))
        rec.log("plots/lights/laser", rr.Scalars(truth["laser_level"]))
        rec.log("plots/lights/led", rr.Scalars(truth["led_level"]))
        if len(sim.stability) > self._margins:
            self._margins = len(sim.stability)
            rec.log("plots/stability", rr.Scalars(sim.stability[-1]))
        if detection.status != "found":
            rec.log("events", rr.TextLog(f"{detection.group} frame: {detection.status}", level=rr.TextLogLevel.WARN))
        if detection.group == "laser":
            if record["centre"] is not None:
                rec.log("plots/centre_error/measured", rr.Scalars(float(np.linalg.norm(record["centre"] - sim.desired_px))))
            centre = sim.true_centre_px(truth["spots_m"])
            if not np.isnan(centre[0]):
                rec.log("plots/centre_error/true", rr.Scalars(float(np.linalg.norm(centre - sim.desired_px))))
            rays = [[laser.origin, laser.spot.point] for laser in sim.lasers if laser.spot is not None]
            rec.log("world/laser/beams", rr.LineStrips3D(rays, radii=0.0003, colors=[0, 255, 0]))
        else:
            if record["depth"] is not None:
                rec.log("plots/depth/estimate", rr.Scalars(record["depth"]))
            rec.log("plots/depth/target", rr.Scalars(sim.scenario.controller.depth_target_m))
        if truth["depth_m"] is not None:
            rec.log("plots/depth/true", rr.Scalars(truth["depth_m"]))
        if not self._jw_logged and sim.stages.jw_hat is not None:
            rec.log("plots/jw/estimate", rr.Scalars(sim.stages.jw_hat.reshape(-1)))
            text = f"J_w used {np.round(sim.stages.jw_hat, 1).tolist()}"
            if sim.jw_true_at_identification is not None:
                rec.log("plots/jw/true", rr.Scalars(sim.jw_true_at_identification.reshape(-1)))
                text += f", true {np.round(sim.jw_true_at_identification, 1).tolist()} (truth, at each move's start)"
            rec.log("events", rr.TextLog(text))
            self._jw_logged = True
