"""Recording of the alignment task: the fixed camera's image with the detected marker and
landmarks, the line through the landmarks, the active stage, and each stage's error."""
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from surgisim.viz.recording import TIMELINE, SceneRecording, scene_blueprint

IMAGE = "world/camera/image"
COLORS = {"marker": [40, 230, 40], "landmark_a": [40, 80, 255], "landmark_b": [40, 220, 230]}


class AlignmentRecorder(SceneRecording):
    def blueprint(self) -> rrb.Blueprint:
        return scene_blueprint("Fixed camera", IMAGE, [
            rrb.TimeSeriesView(name="Stage error (px)", origin="plots/stage_error"),
        ])

    def start(self, sim) -> None:
        super().start(sim)
        self.pinhole(IMAGE, sim.intrinsics)
        self.camera("world/camera", sim.wMc)
        for name, p in sim.landmarks.items():
            self.rec.log(f"world/{name}", rr.Points3D([p], radii=0.0015, colors=[COLORS[name]], labels=name), static=True)
        self._stage = None

    def frame(self, sim, frame, measurement) -> None:
        features = measurement.features
        rec = self.rec
        t = frame.step * sim.dt
        rec.set_time(TIMELINE, duration=t)
        self.image(IMAGE, t, frame.image)
        found = {name: uv for name, uv in features.items() if uv is not None}
        rec.log(f"{IMAGE}/features", rr.Points2D(list(found.values()), radii=3, labels=list(found),
                                                 colors=[COLORS[name] for name in found]))
        if "landmark_a" in found and "landmark_b" in found:
            a, b = found["landmark_a"], found["landmark_b"]
            d = (b - a) / max(np.linalg.norm(b - a), 1e-9)
            rec.log(f"{IMAGE}/line", rr.LineStrips2D([[a - 400 * d, b + 400 * d]], colors=[[255, 255, 255]]))
        sequence = sim.controller.sequence
        if sequence.index < len(sequence.stages):
            goal = getattr(sequence.stages[sequence.index], "goal", None)
            if goal is not None:
                error = sim.true_error(goal, len(sim.truth) - 1)
                if error is not None:
                    rec.log(f"plots/stage_error/{sequence.index}", rr.Scalars(error))
        label = f"{sim.controller.stage}, stage {sequence.index}"
        if label != self._stage:
            rec.log("events", rr.TextLog(label))
            self._stage = label
