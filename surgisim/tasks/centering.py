"""Centering: a fulcrum-constrained laparoscope centres a fixed laser spot (eye-in-hand).

The camera rides on the holder (plants/fulcrum.py); a laser fixed in space marks the organ; the
perception (vision/spots.py SpotPerception) gives the measured pixel "spot"; the law of
[controller] law (point IBVS, control/ibvs.py, by default; parts.py) drives the holder.
Metrics come from the true spot projected by the true camera (ground truth).
"""
from dataclasses import dataclass

import numpy as np

from surgisim import metrics as m
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_loop
from surgisim.fields import choice, num, vector
from surgisim.parts import ControlContext, build_part
from surgisim.runner import Loop, Rows
from surgisim.sections import Calibration, Camera, Faults, Phantom, Robot, Run, Task, Timing
from surgisim.world.lights import LaserPointer


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class Laser:
    origin_m: tuple = vector([0.06, 0.04, 0.16], n=3)
    aim_m: tuple = vector([0.0, 0.0, 0.03], n=3)
    spot_radius_m: float = num(0.0012, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Vision:
    """The perception (parts.py: "package.module:Class", the bundled spot detector by default; its
    own keys join this table)."""

    perception: str = choice("surgisim.vision.spots:SpotPerception")


@dataclass(frozen=True)
class Controller(Timing):
    """The law (parts.py: "package.module:Class", the bundled point IBVS by default; its own keys
    join this table) and the spot's goal."""

    law: str = choice("surgisim.control.ibvs:PointIBVS")
    desired_px: tuple = vector([], n=2)  # empty: the believed principal point (cx, cy)


#: The metrics a run reports (the names [expect] may use), in print order.
METRICS = ("initial_error_px", "final_error_px", "final_measured_error_px", "settling_time_s",
           "max_overshoot_ratio", "detection_error_max_px") + m.COMMON


class Centering(Loop):
    def __init__(self, scenario, recorder=None):
        super().__init__(scenario, scenario.run.physics_dt_s, recorder)
        self.load_holder_world("robot", scenario.robot.camera_frame, "robot.camera_frame", camera_on_tool=True)
        sc = scenario
        self.laser = LaserPointer(self.scene, sc.laser.origin_m, sc.laser.aim_m, sc.laser.spot_radius_m)
        self.controller = self.make_controller()
        self.perception = build_part(sc.vision, "vision", "perception", sc.source, self.context)
        self.measured_px = Rows()     # per processed frame: (u, v), or nan when lost
        self.true_px = Rows()         # per processed frame: (u, v), or nan when out of view (truth)

    def make_controller(self):
        """The [controller] table's law (parts.py), told the holder's model and the intrinsics as
        calibrated (beliefs: calibration.py) and the spot's goal self.desired_px."""
        sc = self.scenario
        ctl, calibration = sc.controller, self.believed_intrinsics
        self.desired_px = np.array(ctl.desired_px or (calibration.cx, calibration.cy))
        self.context = ControlContext(1.0 / ctl.rate_hz, self.model, calibration, {"spot": self.desired_px})
        return build_part(ctl, "controller", "law", sc.source, self.context)

    def true_spot_px(self, wMc: np.ndarray) -> np.ndarray:
        """Projection of the true spot by the true camera; nan when absent or out of view."""
        return self.project_truth(wMc, self.laser.spot.point if self.laser.spot is not None else None)

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        self.laser.update(1.0 if self.lights_on else 0.0)     # off in a lights-off fault (faults.py)
        return {"spot_px": self.true_spot_px(wMc)}

    def process(self, frame: Frame) -> None:
        super().process(frame)
        spot = self.measurement.get("spot")
        self.measured_px.append(spot if spot is not None else np.full(2, np.nan))
        self.true_px.append(frame.truth["spot_px"])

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


TASK = Task("centering", {"robot": Robot, "camera": Camera, "phantom": Phantom, "laser": Laser, "vision": Vision,
                        "controller": Controller, "calibration": Calibration, "run": Run, "faults": Faults},
            METRICS, Centering,
            "surgisim.viz.centering:CenteringRecorder", checks=(check_loop,))
