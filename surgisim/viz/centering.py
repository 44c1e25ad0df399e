"""Recording of the centering task: the scope camera's image with the detected, desired and
rejected spots, the laser ray and spot in 3D, the feature error (measured and true)."""
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.viz.recording import TIMELINE, SceneRecording, scene_blueprint

IMAGE = "world/camera/image"


class CenteringRecorder(SceneRecording):
    def blueprint(self) -> rrb.Blueprint:
        return scene_blueprint("Scope camera", IMAGE, [
            rrb.TimeSeriesView(name="Feature error (px)", origin="plots/feature_error"),
        ])

    def start(self, sim) -> None:
        super().start(sim)
        rec = self.rec
        self.pinhole(IMAGE, sim.intrinsics)
        rec.log("world/laser/origin", rr.Points3D([sim.laser.origin], radii=0.003, colors=[0, 200, 0]), static=True)
        rec.log(f"{IMAGE}/desired", rr.Points2D([sim.desired_px], radii=4, colors=[0, 160, 255], labels="desired"),
                static=True)
        rec.log("plots/feature_error/measured", rr.SeriesLines(names="measured |s - s*|", colors=[255, 120, 0]),
                static=True)
        rec.log("plots/feature_error/true", rr.SeriesLines(names="true |s - s*| (truth)", colors=[120, 120, 120]),
                static=True)
        self._last_status = None

    def frame(self, sim, frame, measurement) -> None:
        """Per processed frame, at its exposure time: camera pose, image, features, errors."""
        detection = measurement.detail
        rec = self.rec
        t = frame.step * sim.dt
        rec.set_time(TIMELINE, duration=t)
        self.camera("world/camera", frame.truth["wMc"])
        self.image(IMAGE, t, frame.image)
        spot = detection.spot
        rec.log(f"{IMAGE}/detected", rr.Points2D([spot.uv] if spot else [], radii=3, colors=[255, 60, 0],
                                                  labels="detected"))
        rec.log(f"{IMAGE}/rejected",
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
