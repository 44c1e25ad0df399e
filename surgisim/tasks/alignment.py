"""Alignment: a marker on the instrument's tip brought onto the line through two landmarks on the
organ, then to a point, by a fixed camera (eye-to-hand; seed 000, visual task specification
and uncalibrated servoing: "point-to-line", serial composition of linked task primitives).

The instrument rides on a fulcrum holder (the krupa task's), the camera is a laparoscope held
still. Two painted landmarks lie on the organ and a green marker sits at the tip (a ball about
the tip, larger than the shaft, which hides part of it). Vision finds
each by colour (vision/colour.py); a landmark partly hidden by the instrument keeps its last whole
sighting (the camera and the organ are still). The scenario's [[sequence]] says what to do with them; the
controller (control/uncalibrated_servo.py) moves trocar_pitch and trocar_yaw, with the marker's
Jacobian from test moves and Broyden updates: no camera or robot model.
Metrics evaluate each stage's goal on the true projections (ground truth): its error when the
stage ended, the maintained alignments' worst error while it ran, and the last stage's at the end.
"""
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim import metrics
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_fixed_camera, check_loop
from surgisim.control.uncalibrated_servo import UncalibratedServo, params_from_section, starting_jacobian
from surgisim.errors import ScenarioError
from surgisim.parts import Measurement
from surgisim.fields import integer, num, vector
from surgisim.runner import Loop
from surgisim.sections import ColourVision, Faults, FixedCamera, Instrument, Phantom, Run, Task
from surgisim.specification import TaskPrimitive, evaluate
from surgisim.tasks.krupa import look_at, seen_centroid
from surgisim.tasks.uncalibrated import UncalibratedController, check_uncalibrated
from surgisim.vision.colour import colour_marker, find_marker
from surgisim.world.lights import Marker, add_patch

# --- the scenario's tables, cross-key rules and metrics ------------------------------------
FEATURES = ("marker", "landmark_a", "landmark_b")


@dataclass(frozen=True)
class Marks:
    """The alignment task's features: two painted landmarks dropped onto the organ below world
    (x, y) (m), and the coloured marker at the instrument's tip."""

    landmark_a_m: tuple = vector([0.0, 0.01], n=2)
    landmark_b_m: tuple = vector([0.02, -0.01], n=2)
    landmark_radius_m: float = num(0.0015, lo=0.0, lo_open=True)
    marker_radius_m: float = num(0.0035, lo=0.0, lo_open=True)   # the coloured ball about the tip


@dataclass(frozen=True)
class MarkVision(ColourVision):
    """The alignment task's marks, each by its OpenCV hue (0-179)."""

    marker_hue: int = integer(60, lo=0, hi=179)          # green
    landmark_a_hue: int = integer(120, lo=0, hi=179)     # blue
    landmark_b_hue: int = integer(90, lo=0, hi=179)      # cyan


#: The metrics a run reports (the names [expect] may use), in print order.
METRICS = ("stage_errors_px", "max_stage_error_px", "final_error_px", "maintained_error_max_px", "stage_done_s", "final_stage",
           "identification_time_s", "broyden_updates", "landmark_held_frames") + metrics.COMMON

INPUTS = (0, 1)   # trocar_pitch, trocar_yaw
MARKER_RGBA = (0.1, 0.9, 0.1, 1.0)
OCCLUDED_AREA = 0.85   # a landmark seen smaller than this fraction of its first sighting is partly hidden
LANDMARK_RGBA = {"landmark_a": (0.1, 0.2, 0.9, 1.0), "landmark_b": (0.1, 0.8, 0.9, 1.0)}


class Alignment(Loop):
    def __init__(self, scenario, recorder=None):
        super().__init__(scenario, scenario.run.physics_dt_s, recorder)
        self.load_holder_world("instrument", "tip", "instrument.urdf", camera_on_tool=False)
        sc = scenario
        self.wMc = look_at(np.array(sc.camera.eye_m), np.array(sc.camera.target_m))
        self.landmarks = {}
        for name, xy in (("landmark_a", sc.marks.landmark_a_m), ("landmark_b", sc.marks.landmark_b_m)):
            placed = add_patch(self.scene, *xy, sc.marks.landmark_radius_m, LANDMARK_RGBA[name])
            if placed is None:
                raise ScenarioError(f"{sc.source}: marks.{name}_m: expected a point above the phantom, got {list(xy)}")
            self.landmarks[name] = placed.wMb[:3, 3]
        self.marker = Marker(self.scene, "ball", (sc.marks.marker_radius_m,), MARKER_RGBA)
        v = sc.vision
        self.detectors = {name: colour_marker(hue, v)
                          for name, hue in (("marker", v.marker_hue), ("landmark_a", v.landmark_a_hue),
                                            ("landmark_b", v.landmark_b_hue))}
        ctl = sc.controller
        params = params_from_section(ctl, INPUTS, "marker")
        self.controller = UncalibratedServo(params, sc.sequence, len(self.plant.q), starting_jacobian(ctl))
        self.measured: list[dict] = []   # per processed frame: {name: px or None}
        self.truth: list[dict] = []      # per processed frame: {name: true px} (truth)
        self.stage_at: list[int] = []    # per processed frame: the sequence's stage index after it
        self._landmark_area: dict = {}   # area (px) of each landmark's first sighting
        self._landmark_seen: dict = {}   # its last whole sighting (px)
        self.landmark_held_frames = 0

    def camera_pose(self) -> np.ndarray:
        return self.wMc

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        tip = self.plant.link_pose("tip")
        self.marker.show(tip, 1.0)
        features = {name: self.project_truth(wMc, p) for name, p in self.landmarks.items()}
        marker = seen_centroid(self.intrinsics, wMc, tip[None, :3, 3], self.scenario.marks.marker_radius_m, tip)[0]
        return {"features_px": {"marker": marker, **features}}

    def process(self, frame: Frame) -> None:
        hsv = cv2.cvtColor(frame.image, cv2.COLOR_RGB2HSV)
        features = {}
        for name, detector in self.detectors.items():
            blob = find_marker(hsv, detector)
            if name in self.landmarks:
                features[name] = self._landmark(name, blob)
            else:
                features[name] = None if blob is None else blob.uv
        self.measurement = Measurement(frame.stamp, frame.encoders, features)
        self.inform_controller()
        self.measured.append(features)
        self.truth.append(frame.truth["features_px"])
        self.stage_at.append(self.controller.sequence.index)

    def _landmark(self, name: str, blob) -> np.ndarray | None:
        """A landmark's pixel: as detected while whole (its area at least OCCLUDED_AREA of the first
        sighting's), else the last whole sighting (the organ and the camera are still; the
        instrument passing over it hides part of it). Held frames are counted."""
        if blob is not None:
            self._landmark_area.setdefault(name, blob.area)
        if blob is not None and blob.area >= OCCLUDED_AREA * self._landmark_area[name]:
            self._landmark_seen[name] = blob.uv
            return blob.uv
        if name in self._landmark_seen:
            self.landmark_held_frames += 1
        return self._landmark_seen.get(name)

    def true_error(self, alignments, k: int) -> float | None:
        """|E| of alignments on the true features of processed frame k (px); None if one is out of view."""
        truth = {name: None if np.isnan(px[0]) else px for name, px in self.truth[k].items()}
        residual = evaluate(alignments, truth)
        return None if residual is None else float(np.linalg.norm(residual.error))

    def task_metrics(self) -> dict:
        ctl = self.controller
        stages = ctl.sequence.stages
        ends = [t for t, _ in ctl.sequence.log[1:]] + [t for t, stage in ctl.stage_log if stage == "done"]
        t = np.array(self.history.frame_t)
        stage_errors, maintained = [], []
        for i, stage in enumerate(stages):
            if not isinstance(stage, TaskPrimitive) or i >= len(ends):
                continue
            k_end = int(np.searchsorted(t, ends[i] - 1e-9))
            stage_errors.append(self.true_error(stage.goal, k_end))
            running = [k for k, index in enumerate(self.stage_at) if index == i]
            maintained += [self.true_error(stage.maintain, k) for k in running if stage.maintain]
        last = next((s for s in reversed(stages) if isinstance(s, TaskPrimitive)), None)
        lost = sum(any(v is None for v in f.values()) for f in self.measured)
        return {"stage_errors_px": stage_errors,
                "max_stage_error_px": max(stage_errors) if stage_errors and None not in stage_errors else None,
                "final_error_px": self.true_error(last.goal, len(self.truth) - 1) if last and self.truth else None,
                "maintained_error_max_px": max((e for e in maintained if e is not None), default=None),
                "stage_done_s": ends, "final_stage": ctl.stage,
                "identification_time_s": ctl.identification_time,
                "broyden_updates": ctl.updates, "landmark_held_frames": self.landmark_held_frames,
                "features_lost_frames": lost}


TASK = Task("alignment", {"instrument": Instrument, "camera": FixedCamera, "phantom": Phantom, "marks": Marks,
                        "vision": MarkVision, "controller": UncalibratedController, "run": Run,
                        "faults": Faults}, METRICS, Alignment,
            "surgisim.viz.alignment:AlignmentRecorder", checks=(check_loop, check_fixed_camera, check_uncalibrated),
            sequence=FEATURES, sequence_inputs=2)
