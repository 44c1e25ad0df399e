"""Centering: a fulcrum-constrained laparoscope centres a fixed laser spot (eye-in-hand).

The camera rides on the holder; a laser fixed in space marks the organ; the spot detector
(vision/spots.py) gives the measured pixel; point IBVS (control/ibvs.py) drives the holder.
Metrics come from the true spot projected by the true camera (ground truth).
"""
import numpy as np

from surgisim import metrics as m
from surgisim.camera.acquisition import Frame
from surgisim.camera.model import Intrinsics
from surgisim.parts import ControlContext, Measurement, law_class, law_params
from surgisim.runner import Loop
from surgisim.vision.spots import SpotDetectorParams, detect_spot
from surgisim.world.lights import LaserPointer


class Centering(Loop):
    def __init__(self, scenario, recorder=None):
        super().__init__(scenario, scenario.run.physics_dt_s, recorder)
        self.load_holder_world("robot", scenario.robot.camera_frame, "robot.camera_frame")
        sc = scenario
        self.laser = LaserPointer(self.scene, sc.laser.origin_m, sc.laser.aim_m, sc.laser.spot_radius_m)
        self.controller = self.make_controller()
        self.detector = SpotDetectorParams(sc.vision.threshold, sc.vision.min_area_px, sc.vision.max_area_px,
                                           sc.vision.max_elongation)
        self.measurement: Measurement | None = None
        self.measured_px: list = []   # per processed frame: (u, v), or nan when lost
        self.true_px: list = []       # per processed frame: (u, v), or nan when out of view (truth)
        if recorder is not None:
            recorder.start(self)

    def make_controller(self):
        """The [controller] table's law (parts.py), told the holder's model, the calibration the
        scenario gives (the true intrinsics by default) and the spot's goal self.desired_px."""
        sc = self.scenario
        c, ctl = sc.camera, sc.controller
        calibration = Intrinsics(*ctl.intrinsics, c.width, c.height) if ctl.intrinsics else self.intrinsics
        self.desired_px = np.array(ctl.desired_px or (calibration.cx, calibration.cy))
        law = law_class(ctl.law, "controller.law", sc.source)
        context = ControlContext(1.0 / ctl.rate_hz, self.plant.holder, calibration, {"spot": self.desired_px})
        return law(law_params(law, ctl), context)

    def true_spot_px(self, wMc: np.ndarray) -> np.ndarray:
        """Projection of the true spot by the true camera; nan when absent or out of view."""
        return self.project_truth(wMc, self.laser.spot.point if self.laser.spot is not None else None)

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        self.laser.update()
        return {"spot_px": self.true_spot_px(wMc)}

    def process(self, frame: Frame) -> None:
        det = detect_spot(frame.image, self.detector)
        spot = det.spot.uv if det.spot is not None else None
        self.measurement = Measurement(frame.step * self.dt, frame.encoders, {"spot": spot}, det)
        self.measured_px.append(spot if spot is not None else np.full(2, np.nan))
        self.true_px.append(frame.truth["spot_px"])
        if self.recorder is not None:
            self.recorder.frame(self, frame, det)

    def command(self) -> np.ndarray | None:
        return self.controller.command(self.t, self.measurement, self.plant.encoders())

    def task_metrics(self) -> dict:
        if not self.true_px:
            return {}
        t = np.array(self.history.frame_t)
        e_true = np.array(self.true_px) - self.desired_px
        e_meas = np.array(self.measured_px) - self.desired_px
        err = np.linalg.norm(e_true, axis=1)
        found = ~np.isnan(e_meas[:, 0])
        in_view = ~np.isnan(err)
        detection_error = np.linalg.norm(np.array(self.measured_px) - np.array(self.true_px), axis=1)[found & in_view]
        return {
            "initial_error_px": float(err[0]),
            "final_error_px": float(err[-1]),
            "final_measured_error_px": float(np.linalg.norm(e_meas[-1])),
            "settling_time_s": m.settling_time(t, err),
            "max_overshoot_ratio": m.max_overshoot_ratio(e_true) if in_view.all() else None,
            "detection_error_max_px": float(detection_error.max()) if len(detection_error) else None,
            "features_lost_frames": int((~found).sum()),
        }
