"""Recording of the heart task: Krupa's views, plus the target's vertical motion (true, as the
controller measures it, and predicted for when its command acts), the tip's residual motion
relative to the target, the tracked heart and breathing rates and the controller's mode."""
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.viz.krupa import KrupaRecorder
from surgisim.viz.recording import TIMELINE, series_colors


class HeartRecorder(KrupaRecorder):
    def task_plots(self) -> list:
        return [rrb.TimeSeriesView(name="Target z motion (mm)", origin="plots/target"),
                rrb.TimeSeriesView(name="Residual (mm)", origin="plots/residual"),
                rrb.TimeSeriesView(name="Tracked rates (Hz)", origin="plots/rates")]

    def start(self, sim) -> None:
        super().start(sim)
        rec = self.rec
        for name, color in (("measured", [255, 120, 0]), ("predicted", [0, 200, 90]), ("true", [120, 120, 120])):
            rec.log(f"plots/target/{name}", rr.SeriesLines(names=f"{name}" + (" (truth)" if name == "true" else ""),
                                                           colors=[color]), static=True)
        rec.log("plots/residual", rr.SeriesLines(names="|tip - target| change since the take-over (truth)"), static=True)
        rec.log("plots/rates", rr.SeriesLines(names=["breathing", "heart"], colors=series_colors(2)), static=True)
        self._rest_z: float | None = None   # the target's height at rest (the task places it after start())
        tr = sim.scenario.tracking
        self.event(f"tracking: {sim.scenario.controller.mode}, predictor: {tr.predictor}, gain {tr.gain:g} /s")

    def frame(self, sim, frame, measurement) -> None:
        super().frame(sim, frame, measurement)
        rec, t = self.rec, frame.step * sim.dt
        if self._rest_z is None:
            self._rest_z = float(sim.true_target(0.0)[2])
        self.organ_pose(t, sim.organ.pose(t))
        rec.log("plots/target/true", rr.Scalars(1e3 * float(sim.true_target(t)[2] - self._rest_z)))
        comp = sim.compensator
        if comp is None or not sim.track or sim.measured is None or sim.measured[0] != frame.stamp:
            return
        _, x, y = sim.measured
        rec.log("plots/target/measured", rr.Scalars(1e3 * float((x + y)[2] - self._rest_z)))
        first = sim.track[0]
        now = sim.track[-1]
        rec.log("plots/residual", rr.Scalars(1e3 * float(np.linalg.norm((now["target"] - now["tip"])
                                                                        - (first["target"] - first["tip"])))))
        predictor = comp.predictors[2]
        if hasattr(predictor, "omegas"):
            rec.log("plots/rates", rr.Scalars(predictor.omegas / (2 * np.pi)))
        if comp.last_prediction is not None:
            t_for, d = comp.last_prediction
            rec.set_time(TIMELINE, duration=t_for)
            rec.log("plots/target/predicted", rr.Scalars(1e3 * float((d + sim.x_ref)[2] - self._rest_z)))
