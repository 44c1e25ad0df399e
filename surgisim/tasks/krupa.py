"""Krupa's laser-pointing instrument: autonomous retrieval and positioning (eye-to-hand).

A laparoscope held still looks at the organ; the instrument on the fulcrum holder projects four
laser spots (fibre frames in robots/laser_instrument.urdf) and carries three LED markers on its
shaft axis. Lasers light the even frames, LEDs the odd ones (world/lights.on_fraction over each
exposure, lights.* in the scenario); vision/blink.py picks them out by temporal high-pass
filtering; vision/cross_ratio.py gives the spot centre and the depth; control/krupa.py runs the
identify -> retrieve -> position stages. Ground truth (true spot and LED pixels, true depth, the
true J_w by finite differences) is kept for metrics only.
"""
from dataclasses import dataclass

import numpy as np

from surgisim import metrics
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_fixed_camera, check_loop, whole
from surgisim.control.krupa import KrupaController, KrupaLaw, KrupaParams, Measurement
from surgisim.errors import ScenarioError
from surgisim.parts import Measurement as PartsMeasurement
from surgisim.fields import integer, num, vector
from surgisim.linalg import cross3, dot_rows, homogeneous
from surgisim.runner import Loop
from surgisim.sections import Calibration, Faults, FixedCamera, Instrument, Phantom, Run, Task, Timing
from surgisim.vision.blink import BlinkDetector, BlinkParams
from surgisim.vision.cross_ratio import depth_from_cross_ratio, spot_centre
from surgisim.world.gl_renderer import HULL_MARGIN
from surgisim.world.lights import LaserPointer, Marker, cast_lasers, on_fraction


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class Lights:
    """Blink schedule of the instrument's lasers and LEDs against the camera's frames.

    Lasers fire during even blink periods, LEDs during odd ones, each for the camera's exposure
    time (camera.exposure_s) at the start of its period; a blink period lasts period_scale camera
    periods and starts phase_s after the first exposure (1, 0: in step with the frames, lasers
    lighting exactly the even exposures and LEDs the odd ones). A light on for part of an exposure
    shows at that fraction of its brightness.
    """

    period_scale: float = num(1.0, lo=0.0, lo_open=True)
    phase_s: float = num(0.0)
    spot_radius_m: float = num(0.001, lo=0.0, lo_open=True)
    led_radius_m: float = num(0.0035, lo=0.0, lo_open=True)   # each LED, a ball on the shaft's axis


@dataclass(frozen=True)
class BlinkVision:
    """Temporal high-pass detection (vision/blink.py)."""

    diff_threshold: int = integer(50, lo=1, hi=254)
    min_area_px: int = integer(4, lo=1)
    max_area_px: int = integer(400, lo=1)
    max_elongation: float = num(2.0, lo=1.0)
    max_motion_px: int = integer(6, lo=0)
    collinear_tol_px: float = num(1.0, lo=0.0, lo_open=True)
    carry_s: float = num(0.2, lo=0.0)       # a laser group with one spot hidden is completed this long (s)


@dataclass(frozen=True)
class KrupaStages(Timing):
    """Identification, retrieval and positioning (seed 003, "Control of the position of the spot")."""

    gain: float = num(2.0, lo=0.0)                 # spot-centre servo, 1/s
    depth_gain: float = num(2.0, lo=0.0)           # insertion servo, 1/s
    desired_px: tuple = vector([], n=2)            # empty: the image centre
    depth_target_m: float = num(0.01, lo=0.0, lo_open=True)
    identify_rate: float = num(0.1, lo=0.0, lo_open=True)    # rad/s of each open-loop move
    identify_time_s: float = num(0.4, lo=0.0, lo_open=True)  # dT of each move
    identify_settle_s: float = num(0.1, lo=0.0)             # wait before reading the image
    retrieval_done_px: float = num(2.0, lo=0.0, lo_open=True)
    retrieval_done_hold_s: float = num(0.3, lo=0.0)
    approach_mps: float = num(0.02, lo=0.0)                  # blind insertion until the markers show
    approach_max_m: float = num(0.08, lo=0.0)
    jw_px_per_rad: tuple = vector([], n=4)                   # [J11, J12, J21, J22]; empty: identify


def check_krupa(where: str, s) -> None:
    """The krupa task's relations between keys."""
    for key, rows, index, what in (("phantom.flashers", s.phantom.flashers, 2, "a frequency_hz > 0"),
                                   ("phantom.bright_patches", s.phantom.bright_patches, 2, "a radius_m > 0")):
        for row in rows:
            if not row[index] > 0:
                raise ScenarioError(f"{where}: {key}: expected rows with {what}, got {list(row)}")
    if not s.lights.led_radius_m > DRAWN_SHAFT_RADIUS:
        raise ScenarioError(f"{where}: lights.led_radius_m: expected a ball larger than the shaft it sits on "
                            f"(> {DRAWN_SHAFT_RADIUS:g} m as drawn), got {s.lights.led_radius_m:g}")
    ctl = s.controller
    if ctl.jw_px_per_rad and abs(np.linalg.det(np.reshape(ctl.jw_px_per_rad, (2, 2)))) < 1e-9:
        raise ScenarioError(f"{where}: controller.jw_px_per_rad: expected an invertible 2x2 matrix, "
                            f"got {list(ctl.jw_px_per_rad)}")
    periods = ctl.identify_time_s * ctl.rate_hz
    if not whole(periods) or round(periods) < 1:
        raise ScenarioError(f"{where}: controller.identify_time_s: expected a whole number of control periods "
                            f"({1.0 / ctl.rate_hz:g} s), got {ctl.identify_time_s:g}")
    if ctl.identify_settle_s < ctl.compute_delay_s:
        raise ScenarioError(f"{where}: controller.identify_settle_s: expected at least controller.compute_delay_s "
                            f"({ctl.compute_delay_s:g} s), got {ctl.identify_settle_s:g}")


#: The metrics a run reports (the names [expect] may use), in print order.
METRICS = ("retrieval_time_s", "final_error_px", "depth_error_mm", "final_depth_mm", "final_depth_error_mm",
           "jw_relative_error", "jw_stable", "detection_precision", "detection_recall", "final_stage") + metrics.COMMON

FIBRES = [f"fibre_{i}" for i in range(4)]
LEDS = [f"led_{i}" for i in range(3)]
LED_RGBA = (1.0, 1.0, 0.55, 1.0)
SHAFT_RADIUS = 0.002     # m, as in laser_instrument.urdf
SHAFT_LENGTH = 0.3      # m
# The shaft as both renderers draw it (TinyRenderer's hull of the URDF's cylinder, pushed out by
# Bullet's margin), m: a ball on its axis shows only if it is larger.
DRAWN_SHAFT_RADIUS = SHAFT_RADIUS + HULL_MARGIN
MATCH_PX = 2.0            # a reported feature within this of a true one is a true positive
LED_CHUNK = 128           # frames whose LED truth is computed at once (bounds the temporaries' memory)
_FD_STEP = 1e-3           # rad, finite-difference step of the true J_w


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """wMc of a camera at eye looking at target, OpenCV axes, with world -y at the image bottom."""
    z = (target - eye) / np.linalg.norm(target - eye)
    y = np.array([0.0, -1.0, 0.0]) + z[1] * z   # world -y, made orthogonal to z
    y /= np.linalg.norm(y)
    return homogeneous(np.column_stack([cross3(y, z), y, z]), eye)


# Unit vectors spread evenly over the sphere (a Fibonacci lattice of 600): a ball's surface.
_K = np.arange(600) + 0.5
_SPHERE = np.column_stack([np.sqrt(1 - (1 - 2 * _K / 600) ** 2) * np.cos(np.pi * (1 + 5**0.5) * _K),
                           np.sqrt(1 - (1 - 2 * _K / 600) ** 2) * np.sin(np.pi * (1 + 5**0.5) * _K), 1 - 2 * _K / 600])


def seen_centroid(intrinsics, wMc: np.ndarray, centres: np.ndarray, radius: float, wMtip: np.ndarray) -> np.ndarray:
    """Where balls of radius (m) about centres (n, 3; world) on the instrument's shaft show in the
    image of the true camera (intrinsics, at wMc) (px, (n, 2); truth): for each, the centroid of
    the projections of its surface points that face the camera and that the drawn shaft (from
    the tip wMtip back SHAFT_LENGTH) does not hide, each weighted by the solid angle it shows
    (cos / distance^2); nan for a ball that does not show wholly in view. Not its centre's
    projection: the shaft hides part of it. Frames at once: wMc and wMtip (..., 4, 4), centres
    (..., n, 3), pixels (..., n, 2), the same leading axes for all three."""
    eye, tip = wMc[..., None, None, :3, 3], wMtip[..., None, None, :3, 3]          # (..., 1, 1, 3)
    points = np.asarray(centres, dtype=float)[..., :, None, :] + radius * _SPHERE  # (..., n, 600, 3)
    view = eye - points
    distance = np.sqrt(dot_rows(view, view))
    facing = dot_rows(_SPHERE, view) / distance
    shown = facing > 0          # and not hidden by the shaft: tested where facing only
    end = tip - SHAFT_LENGTH * wMtip[..., None, None, :3, 2]
    shown[shown] = segment_distances(np.broadcast_to(eye, points.shape)[shown], points[shown],
                                     np.broadcast_to(tip, points.shape)[shown],
                                     np.broadcast_to(end, points.shape)[shown]) > DRAWN_SHAFT_RADIUS
    px = intrinsics.project_world(wMc, points.reshape(*points.shape[:-3], -1, 3)).reshape(*points.shape[:-1], 2)
    weight = np.where(shown, facing / distance**2, 0.0)
    centroid = np.einsum("...p,...pc->...c", weight, np.where(shown[..., None], px, 0.0))
    whole = shown.any(axis=-1) & ~(shown & np.isnan(px[..., 0])).any(axis=-1)
    return np.where(whole[..., None], centroid / np.maximum(weight.sum(axis=-1), 1e-300)[..., None], np.nan)


def beam_rays(fibre_poses: list) -> list:
    """(origin, unit direction) of the beam of each fibre's pose (world): along its z, from half a
    millimetre ahead of the fibre's face."""
    return [(M[:3, 3] + 5e-4 * M[:3, 2], M[:3, 2]) for M in fibre_poses]


def segment_distances(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Smallest distance (m) between segments a0-a1 and b0-b1, points (..., 3) broadcast against
    each other (one segment b0-b1 against many a0-a1, say), exact (Ericson, "Real-Time Collision
    Detection", 5.1.9: the closest points of the lines, clamped to the segments)."""
    u, v, w = a1 - a0, b1 - b0, a0 - b0
    a, b, c, d, e = dot_rows(u, u), dot_rows(u, v), dot_rows(v, v), dot_rows(u, w), dot_rows(w, v)
    det = a * c - b * b
    s = np.where(det > 1e-18 * a * c, np.clip((b * e - c * d) / np.where(det > 0, det, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + e) / c
    s = np.where(t < 0, np.clip(-d / a, 0.0, 1.0), np.where(t > 1, np.clip((b - d) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    gap = w + s[..., None] * u - t[..., None] * v
    return np.sqrt(dot_rows(gap, gap))


class Krupa(Loop):
    """The instrument on its holder, a fixed camera, blink detection and the stage machine."""

    def __init__(self, scenario, recorder=None):
        super().__init__(scenario, scenario.run.physics_dt_s, recorder)
        self.load_holder_world("instrument", "tip", "instrument.urdf", camera_on_tool=False)
        sc = scenario
        missing = [name for name in FIBRES + LEDS if name not in self.plant.links]
        if missing:
            raise ScenarioError(f"{sc.source}: instrument.urdf: expected links {', '.join(FIBRES + LEDS)}, "
                                f"missing {', '.join(missing)}")
        self.wMc = look_at(np.array(sc.camera.eye_m), np.array(sc.camera.target_m))
        self.wMc_believed = self.wMc @ self.errors.registration      # the camera's pose as registered
        self.led_offsets_m = self.believed_led_offsets()
        self.lasers = [LaserPointer(self.scene, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], sc.lights.spot_radius_m)
                       for _ in FIBRES]
        self.leds = [Marker(self.scene, "ball", (sc.lights.led_radius_m,), LED_RGBA) for _ in LEDS]
        v = sc.vision
        self.detector = BlinkDetector(BlinkParams(v.diff_threshold, v.min_area_px, v.max_area_px, v.max_elongation,
                                                  v.max_motion_px, v.collinear_tol_px,
                                                  round(v.carry_s * sc.camera.rate_hz / 2)))
        ctl = sc.controller
        self.desired_px = np.array(ctl.desired_px or (self.intrinsics.cx, self.intrinsics.cy))
        self.stages = KrupaController(KrupaParams(
            ctl.gain, ctl.depth_gain, self.desired_px, ctl.depth_target_m, ctl.identify_rate, ctl.identify_time_s,
            ctl.identify_settle_s, ctl.retrieval_done_px, ctl.retrieval_done_hold_s, ctl.approach_mps,
            ctl.approach_max_m), np.array(ctl.jw_px_per_rad).reshape(2, 2) if ctl.jw_px_per_rad else None)
        self.controller = KrupaLaw(self.stages, self.model, self.control_every * self.dt)
        self.blink_period = 2.0 / sc.camera.rate_hz * sc.lights.period_scale
        self.centre: Measurement | None = None
        self.depth: Measurement | None = None
        self.frames: list[dict] = []      # per delivered frame: what vision reported, and the truth
        self.jw_true_columns: dict[int, np.ndarray] = {}  # true J_w column at each move's start
        self.jw_true_at_identification: np.ndarray | None = None
        self.stability: list[float] = []  # min eigenvalue of sym(J Jhat^-1) at laser frames (truth)

    def camera_pose(self) -> np.ndarray:
        return self.wMc

    def believed_led_offsets(self) -> np.ndarray:
        """The LEDs' distances behind the tip along the shaft (m, tip-most first) that the depth
        estimator believes: the URDF's (the instrument as built) off by the calibration's errors."""
        q = self.plant.q
        tip = self.plant.holder.frame_pose("tip", q)
        true = np.array([-(np.linalg.inv(tip) @ self.plant.holder.frame_pose(name, q))[2, 3] for name in LEDS])
        believed = true + self.errors.led_m
        if not 0 <= believed[0] < believed[1] < believed[2]:
            raise ScenarioError(f"{self.scenario.source}: calibration.led_error_m: expected LED offsets that stay "
                                f"increasing (tip-most first), got {np.round(believed, 5).tolist()} m")
        return believed

    # --- the world at an exposure -------------------------------------------------------------
    def _fibre_rays(self, q: np.ndarray | None = None) -> list:
        """(origin, unit direction) of each beam in the world (truth): from PyBullet's fibre links
        as the robot is posed, or from the holder's model at joints q."""
        return beam_rays(self.plant.link_poses(FIBRES) if q is None
                         else [self.plant.holder.frame_pose(f, q) for f in FIBRES])

    def _cast_fibres(self, level: float, poses: list) -> list:
        """Cast and draw the four spots at this brightness from the fibres' poses; their world
        points (None: no hit)."""
        for laser, (origin, direction) in zip(self.lasers, beam_rays(poses)):
            laser.set_ray(origin, direction)
        return [None if spot is None else spot.point for spot in cast_lasers(self.lasers, level)]

    def visible(self, wP: np.ndarray, wMtip: np.ndarray, slack: float = 5e-4) -> np.ndarray:
        """For each world point wP (n, 3): True when neither the tissue (ray cast) nor the
        instrument's shaft (a cylinder of DRAWN_SHAFT_RADIUS, as the camera sees it, from the tip
        wMtip back SHAFT_LENGTH) lies between the camera and it (truth)."""
        eye = self.wMc[:3, 3]
        hits, _ = self.scene.ray_cast_batch(np.tile(eye, (len(wP), 1)), wP + (wP - eye) * 1e-3)
        hidden = np.linalg.norm(hits - eye, axis=1) < np.linalg.norm(wP - eye, axis=1) - slack   # nan: no hit
        tip = wMtip[:3, 3]
        return ~hidden & (segment_distances(eye, wP, tip, tip - SHAFT_LENGTH * wMtip[:3, 2]) > DRAWN_SHAFT_RADIUS)

    def _truth_px(self, points: list, wMtip: np.ndarray) -> np.ndarray:
        """True pixels (n, 2) of world points (None: absent) seen by the true camera; nan where
        absent, out of view or hidden (visible)."""
        px = np.full((len(points), 2), np.nan)
        present = [k for k, p in enumerate(points) if p is not None]
        if present:
            P = np.array([points[k] for k in present])
            seen = self.visible(P, wMtip)
            px[np.array(present)[seen]] = self.project_truth(self.wMc, P[seen])
        return px

    def true_depth(self, M: np.ndarray | None = None) -> float | None:
        """Distance (m) from the tip (pose M, the current one by default) along the shaft axis to
        the tissue (truth)."""
        M = self.plant.link_pose("tip") if M is None else M
        hit = self.scene.ray_cast(M[:3, 3] + 1e-4 * M[:3, 2], M[:3, 3] + 0.5 * M[:3, 2])
        return None if hit is None else float(np.linalg.norm(hit[0] - M[:3, 3]))

    def true_centre_px(self, points: list) -> np.ndarray:
        """True image spot centre: the diagonals of the projections of the spots' world points
        (truth); nan when a spot is missing (None) or out of view."""
        if any(p is None for p in points):
            return np.full(2, np.nan)
        px = self.project_truth(self.wMc, np.array(points))
        if np.isnan(px).any():
            return np.full(2, np.nan)
        centre = spot_centre(px)
        return np.full(2, np.nan) if centre is None else centre

    def true_leds_px(self, frames: list) -> np.ndarray:
        """The LEDs' true pixels (len(frames), len(LEDS), 2; px, the true camera) in each exposed
        frame where they were lit (seen_centroid, from the frame's truth), nan where unlit or not
        wholly in view; the frames in chunks of LED_CHUNK."""
        px = np.full((len(frames), len(LEDS), 2), np.nan)
        lit = np.flatnonzero([f["truth"]["led_level"] > 0 for f in frames])
        for start in range(0, len(lit), LED_CHUNK):
            chunk = lit[start:start + LED_CHUNK]
            truth = [frames[k]["truth"] for k in chunk]
            px[chunk] = seen_centroid(self.intrinsics, np.array([t["wMc"] for t in truth]),
                                      np.array([t["led_centres_m"] for t in truth]), self.scenario.lights.led_radius_m,
                                      np.array([t["wMtip"] for t in truth]))
        return px

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        t0 = self.t
        # Each light fires for one exposure time per blink: lasers at the start of even blink
        # periods, LEDs half a cycle later; in step with the frames each lights its own exposure.
        phase, cycle = self.scenario.lights.phase_s, self.blink_period
        lit = 1.0 if self.lights_on else 0.0     # a lights-off fault (faults.py) darkens both
        laser_level = lit * on_fraction(t0, t0 + self.exposure_s, cycle, phase, self.exposure_s)
        led_level = lit * on_fraction(t0, t0 + self.exposure_s, cycle, phase + cycle / 2, self.exposure_s)
        poses = self.plant.link_poses(FIBRES + ["tip"] + LEDS)
        fibres, wMtip, leds = poses[:len(FIBRES)], poses[len(FIBRES)], poses[len(FIBRES) + 1:]
        spots = self._cast_fibres(laser_level, fibres)
        for led, wMb in zip(self.leds, leds):
            led.show(wMb, led_level)
        # The spots' true pixels where they are lit (nan where not: the detection scores read them
        # there only); the spots' (None: absent) and LEDs' world points and the tip's pose, for the
        # pixels computed where they are read (true_centre_px, true_leds_px).
        return {"laser_level": laser_level, "led_level": led_level,
                "spots_px": self._truth_px(spots, wMtip) if laser_level > 0 else np.full((len(spots), 2), np.nan),
                "led_centres_m": np.array([M[:3, 3] for M in leds]), "spots_m": spots, "wMtip": wMtip,
                "depth_m": self.true_depth(wMtip)}

    # --- perception ----------------------------------------------------------------------------
    def process(self, frame: Frame) -> None:
        det = self.perceive(frame)
        self.measurement = PartsMeasurement(frame.stamp, frame.encoders, {"centre": self.centre, "depth": self.depth}, det)

    def perceive(self, frame: Frame):
        """Blink detection, the spot centre or the cross-ratio depth of a delivered frame; its
        record and stability score (truth). Returns the detection (for the recorder, which sees
        the frame once a subclass has perceived it too)."""
        index = len(self.frames)
        group = "laser" if index % 2 == 0 else "led"   # the acquisition's schedule, not the lights'
        det = self.detector.detect(frame.image, group)
        if group == "laser":
            centre = spot_centre(det.features) if det.features is not None else None
            self.centre = Measurement(frame.stamp, centre) if centre is not None else None
        else:
            # The markers of this frame with the spot centre of the last laser frame, one frame older.
            depth = (depth_from_cross_ratio(det.features, self.centre.value, self.led_offsets_m)
                     if det.features is not None and self.centre is not None else None)
            self.depth = Measurement(frame.stamp, depth) if depth is not None else None
        self.frames.append({"t": frame.t, "group": group, "detection": det, "truth": frame.truth,
                            "centre": None if self.centre is None else self.centre.value,
                            "depth": None if self.depth is None or group == "laser" else self.depth.value,
                            "stage": self.stages.stage})
        if group == "laser" and self.stages.jw_hat is not None and self.scores_stability():
            self.stability.append(self.stability_margin())
        return det

    # --- control ---------------------------------------------------------------------------------
    def command(self) -> np.ndarray:
        """The controller's joint rates; the true J_w column at each identification move's start
        (truth, for the metrics only)."""
        q_dot = super().command()
        axis = self.stages.moving_axis
        if axis is not None and axis not in self.jw_true_columns:
            self.jw_true_columns[axis] = self.true_jw()[:, axis]
            if len(self.jw_true_columns) == 2:
                self.jw_true_at_identification = np.column_stack([self.jw_true_columns[0], self.jw_true_columns[1]])
        return q_dot

    # --- truth for metrics -----------------------------------------------------------------------
    def true_jw(self) -> np.ndarray:
        """True J_w (px/rad: spot-centre image motion per rotation about the trocar's x, y) by
        central differences of the true spot centre, beams cast without drawing from the holder's
        model at the displaced joints: the simulated robot does not move."""
        q0 = self.plant.q.copy()
        Jt_inv = np.linalg.inv(self.plant.holder.trocar_jacobian(q0))
        columns = []
        for axis in range(2):
            centres = []
            for sign in (1.0, -1.0):
                q = q0 + Jt_inv @ (sign * _FD_STEP * np.eye(4)[axis])
                origins, directions = np.array(self._fibre_rays(q)).transpose(1, 0, 2)
                hits, _ = self.scene.ray_cast_batch(origins, origins + directions)
                centres.append(self.true_centre_px([None if np.isnan(h[0]) else h for h in hits]))
            columns.append((centres[0] - centres[1]) / (2 * _FD_STEP))
        return np.column_stack(columns)

    def scores_stability(self) -> bool:
        """Whether this frame's J_w stability margin is scored (truth, costly: four beams cast)."""
        return True

    def stability_margin(self) -> float:
        """Smallest eigenvalue of the symmetric part of J Jhat^-1 (> 0: the loop converges)."""
        M = self.true_jw() @ np.linalg.inv(self.stages.jw_hat)
        return float(np.linalg.eigvalsh((M + M.T) / 2).min())

    def task_metrics(self) -> dict:
        ctl = self.stages
        stages = dict((s, t) for t, s in reversed(ctl.stage_log))
        retrieval = stages.get("position", None)
        out = {"final_stage": ctl.stage, "retrieval_time_s": None if retrieval is None else retrieval - stages["retrieve"]}
        if ctl.jw_hat is not None and self.jw_true_at_identification is not None:
            J = self.jw_true_at_identification
            out["jw_relative_error"] = float(np.linalg.norm(ctl.jw_hat - J) / np.linalg.norm(J))
        margins = [x for x in self.stability if np.isfinite(x)]
        if margins:
            out["jw_stable"] = bool(min(margins) > 0)
        laser_frames = [f for f in self.frames if f["group"] == "laser"]
        if laser_frames:   # the last laser frame's: a centre out of view there fails (None), not an earlier frame's
            centre = self.true_centre_px(laser_frames[-1]["truth"]["spots_m"])
            out["final_error_px"] = None if np.isnan(centre[0]) else float(np.linalg.norm(centre - self.desired_px))
        depth_frames = [f for f in self.frames if f["depth"] is not None and f["truth"]["depth_m"] is not None]
        if depth_frames:
            last = depth_frames[-1]
            out["depth_error_mm"] = 1e3 * abs(last["depth"] - last["truth"]["depth_m"])
        final_depth = self.true_depth()
        if final_depth is not None:
            out["final_depth_mm"] = 1e3 * final_depth
            out["final_depth_error_mm"] = 1e3 * abs(final_depth - self.scenario.controller.depth_target_m)
        out.update(self.detection_scores())
        return out

    def detection_scores(self) -> dict:
        """Precision: the reported spots and markers that lie within MATCH_PX of a true one that
        was lit (for any part of the exposure) and in view. Recall: over the frames in which a
        group (4 spots or 3 markers) was lit for at least half the exposure and wholly in view
        (the detector reports whole groups only), the true features of those groups reported.
        Frames before the filter has two frames of history are left out. features_lost_frames:
        those frames with nothing reported."""
        tp = fp = expected = found = lost = 0
        frames = self.frames[2:]
        for f, leds_px in zip(frames, self.true_leds_px(frames)):
            truth = f["truth"]
            true_px = {"laser": truth["spots_px"], "led": leds_px}
            reported = np.empty((0, 2)) if f["detection"].features is None else np.reshape(f["detection"].features, (-1, 2))
            lit = [true_px[g] for g in ("laser", "led") if truth[f"{g}_level"] > 0]
            hits = int(_near(reported, lit).sum())          # a nan (not in view) is near nothing
            tp, fp = tp + hits, fp + len(reported) - hits
            bright = [true_px[g] for g in ("laser", "led") if truth[f"{g}_level"] >= 0.5]
            whole = [px for px in bright if not np.isnan(px).any()]
            if whole:
                expected += sum(len(px) for px in whole)
                found += int(_near(np.concatenate(whole), [reported]).sum())
                lost += not len(reported)
        return {"detection_precision": tp / (tp + fp) if tp + fp else None,
                "detection_recall": found / expected if expected else None, "features_lost_frames": lost}


def _near(points: np.ndarray, groups: list) -> np.ndarray:
    """For each of points (n, 2; px) whether any point of groups (arrays (m, 2)) lies within MATCH_PX."""
    others = np.concatenate(groups) if groups else np.empty((0, 2))
    return (np.linalg.norm(points[:, None] - others[None], axis=-1) < MATCH_PX).any(axis=1)


TASK = Task("krupa", {"instrument": Instrument, "camera": FixedCamera, "phantom": Phantom, "lights": Lights,
                    "vision": BlinkVision, "controller": KrupaStages, "calibration": Calibration, "run": Run,
                    "faults": Faults}, METRICS, Krupa,
            "surgisim.viz.krupa:KrupaRecorder", checks=(check_loop, check_fixed_camera, check_krupa))
