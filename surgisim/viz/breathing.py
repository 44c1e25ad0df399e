"""Recording of the breathing task: the scope image with the detected mark and the goal; the
disturbance the controller estimates, its prediction and the true one; the residual."""
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.viz.recording import TIMELINE, SceneRecording, scene_blueprint

IMAGE = "world/camera/image"


class BreathingRecorder(SceneRecording):
    def blueprint(self) -> rrb.Blueprint:
        return scene_blueprint("Scope camera", IMAGE, [
            rrb.TimeSeriesView(name="Disturbance u (px)", origin="plots/disturbance"),
            rrb.TimeSeriesView(name="Residual (px)", origin="plots/residual"),
        ])

    def start(self, sim) -> None:
        super().start(sim)
        rec = self.rec
        self.pinhole(IMAGE, sim.intrinsics)
        rec.log(f"{IMAGE}/desired", rr.Points2D([sim.desired_px], radii=4, colors=[0, 160, 255], labels="desired"),
                static=True)
        for name, color in (("estimated", [255, 120, 0]), ("predicted", [0, 200, 90]), ("true", [120, 120, 120])):
            rec.log(f"plots/disturbance/{name}", rr.SeriesLines(names=f"{name} d_u" + (" (truth)" if name == "true" else ""),
                                                                colors=[color]), static=True)
        self.event(f"controller: {sim.scenario.controller.mode}, predictor: {sim.scenario.controller.predictor}")

    def frame(self, sim, frame, measurement) -> None:
        blob = measurement.detail
        rec = self.rec
        t = frame.step * sim.dt
        rec.set_time(TIMELINE, duration=t)
        self.camera("world/camera", frame.truth["wMc"])
        self.image(IMAGE, t, frame.image)
        rec.log(f"{IMAGE}/mark", rr.Points2D([blob.uv] if blob else [], radii=3, colors=[255, 60, 0], labels="mark"))
        self.organ_pose(t, sim.organ.pose(t))
        ctl = sim.compensator
        if ctl is not None and not np.isnan(ctl.d_last[0]):
            rec.log("plots/disturbance/estimated", rr.Scalars(float(ctl.d_last[0])))
        rec.log("plots/disturbance/true", rr.Scalars(float(sim.true_disturbance_px(t)[0])))
        true_px = frame.truth["mark_px"]
        if not np.isnan(true_px[0]):
            rec.log("plots/residual", rr.Scalars(float(np.linalg.norm(true_px - sim.desired_px))))
        if sim.predictions:
            t_for, d = sim.predictions[-1]
            rec.set_time(TIMELINE, duration=t_for)
            rec.log("plots/disturbance/predicted", rr.Scalars(float(d[0])))
