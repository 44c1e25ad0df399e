"""Berry's navigation around an unknown object (Berry, Martinet & Gallice, seed 002, Sec. 3.2).

A free-flying camera keeps an unknown object centred at a constant apparent size while it moves
around it. The world is the liver phantom in its cavity with the object resting on the liver: an
ellipsoid of a distinct colour (a dye-stained nodule), a fine UV mesh made at run time.

Vision (pixels only): the object is segmented by colour in HSV (largest connected component),
and features/bounding_box.py gives s = (x_c, y_c, L_L), normalized, with the projection axis
Delta orthogonal to the navigation direction in the image ("an axis of projection Delta is
defined in image space as orthogonal to this direction of motion", Sec. 3.3; navigation.axis =
"parallel" turns it along the motion, to show the T_z coupling Berry avoids).

Control: the hybrid law of control/hybrid_task.py on the inputs u = (v_x, v_y, v_z, z* w_x,
z* w_y) (Berry's 5 DOF, Omega_z = 0; rotation rates scaled by the depth estimate z* so that the
null-space projector weighs m/s against m/s). Primary task e1 = s - s*, s* = (0, 0, L*), with
Berry's interaction matrix at equilibrium M_R (nu_1* = 0, nu_2* = 1/z*, alpha* = Y_S* = 0), z* an
estimate. Secondary task: h_s = 1/2 |p - p0 - V t|^2 with p the camera's odometry (its commanded
translation integrated along its own x and y axes, as a robot knows its own motion) and V the
navigation velocity (camera frame); its projector is Ker(M_R) = span{(1, 0, 0, 0, -1),
(0, 1, 0, 1, 0)} in u, so gamma = 2 makes the feed-forward move the camera at exactly V along the
orbit of radius z*. Navigation is off until navigation.start_s (the positioning phase), then on;
its clock runs only while the object is seen. A lost object gives a zero twist.

Loop (runner.Loop, one physics step per frame T = 1 / camera.rate_hz, camera rate = control
rate, no compute delay): expose the frame at the current pose (queued with camera.latency_s,
whole frames), deliver due frames to vision, compute the twist from the latest measurement, move
the camera wMc <- wMc exp(v_c T) (plants/free_camera.py).

Ground truth, for metrics only: the object's exact image box and projected length, from its
image conic (the dual quadric projected by the true camera); the rendered mesh is inscribed in
that ellipsoid, its silhouette within 1 - cos(pi / 64) = 0.12 % of it.
"""
import math
from dataclasses import dataclass

import cv2
import numpy as np

from surgisim.camera.acquisition import Frame
from surgisim.camera.model import Intrinsics
from surgisim.checks import check_lens, check_view_distance, whole
from surgisim.control.hybrid_task import NavigationLaw
from surgisim.errors import ScenarioError, loading
from surgisim.features.bounding_box import BoundingBox, bounding_box_from_mask
from surgisim.fields import choice, integer, names, num, resolve, vector
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.parts import Measurement
from surgisim.plants.free_camera import FreeCamera
from surgisim.runner import Loop
from surgisim.sections import BarePhantom, Calibration, Camera, Faults, Task
from surgisim.tasks.krupa import look_at
from surgisim.world.scene import Scene, pb


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class UnknownObject:
    """Berry's unknown object (tasks/berry.py): an ellipsoid, axes along the world's, resting on
    the organ below position_m = [x, y] (world, m) with its lowest point sink_m into the tissue;
    rgb its colour (0-1 each)."""

    position_m: tuple = vector([0.0, 0.0], n=2)
    semi_axes_m: tuple = vector([0.012, 0.009, 0.007], n=3, lo=1e-4)
    rgb: tuple = vector([0.15, 0.3, 0.85], n=3, lo=0.0, hi=1.0)
    sink_m: float = num(0.001, lo=0.0)


@dataclass(frozen=True)
class CameraStart:
    """A free camera's start pose: at eye_m looking at target_m (world, m; world -y at the image
    bottom)."""

    eye_m: tuple = vector([0.004, -0.01, 0.125], n=3)
    target_m: tuple = vector([0.0, 0.004, 0.04], n=3)


@dataclass(frozen=True)
class Navigation:
    """Berry's secondary task: travel at velocity_mps = [Vx, Vy] along the camera's x and y axes
    from start_s on; the projection axis Delta "orthogonal" to that direction in the image (Berry)
    or "parallel" to it."""

    velocity_mps: tuple = vector([-0.007, 0.0], n=2)
    start_s: float = num(3.0, lo=0.0)
    axis: str = choice("orthogonal", "orthogonal", "parallel")


@dataclass(frozen=True)
class BerryController:
    """Berry's hybrid law (eq. 14): gain lambda (1/s), gamma (weight of the secondary task; 2 moves
    the camera at the navigation velocity), the depth estimate z* (m) of the interaction matrix at
    equilibrium, and L* as the object's desired length on Delta (px)."""

    gain: float = num(3.0, lo=0.0, lo_open=True)
    gamma: float = num(2.0, lo=0.0)
    z_estimate_m: float = num(0.065, lo=0.0, lo_open=True)
    desired_size_px: float = num(72.0, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class HsvRange:
    """Colour segmentation: pixels within [hsv_low, hsv_high] (OpenCV's H 0-179, S and V 0-255),
    the largest 8-connected region, at least min_area_px."""

    hsv_low: tuple = vector([100.0, 100.0, 40.0], n=3, lo=0.0, hi=255.0)
    hsv_high: tuple = vector([130.0, 255.0, 255.0], n=3, lo=0.0, hi=255.0)
    min_area_px: int = integer(30, lo=1)


@dataclass(frozen=True)
class FrameRun:
    """A run stepped once per camera frame (no separate physics step)."""

    duration_s: float = num(10.0, lo=0.0, lo_open=True)
    seed: int = integer(0, lo=0)
    record_image_hz: float = num(25.0, lo=0.0, lo_open=True)
    observers: tuple = names([])   # as [run] observers of the other tasks (sections.Run)


def check_berry(where: str, s) -> None:
    """The berry task (a free camera stepped once per frame): latency in whole frames, a lens and
    principal point that make sense, a travel direction, a colour range, a start pose. (A run
    that ends before navigation.start_s is a positioning run; its travel metrics are None.)"""
    c, nav, vision = s.camera, s.navigation, s.vision
    frames = c.latency_s * c.rate_hz
    if not whole(frames):
        raise ScenarioError(f"{where}: camera.latency_s: expected a whole number of camera periods "
                            f"({1.0 / c.rate_hz:g} s), got {c.latency_s:g}")
    check_lens(where, c)
    if not any(nav.velocity_mps):
        raise ScenarioError(f"{where}: navigation.velocity_mps: expected a non-zero [Vx, Vy] (it sets the "
                            f"direction of travel and the axis Delta), got {list(nav.velocity_mps)}")
    if vision.hsv_high[0] > 179 or any(lo > hi for lo, hi in zip(vision.hsv_low, vision.hsv_high)):
        raise ScenarioError(f"{where}: vision.hsv_high: expected [H <= 179, S, V] each >= vision.hsv_low "
                            f"{list(vision.hsv_low)}, got {list(vision.hsv_high)}")
    if not s.controller.desired_size_px < min(c.width, c.height):
        raise ScenarioError(f"{where}: controller.desired_size_px: expected less than the image's smaller side "
                            f"({min(c.width, c.height)} px), got {s.controller.desired_size_px:g}")
    check_view_distance(where, "start", s.start.eye_m, s.start.target_m)
    view = np.subtract(s.start.target_m, s.start.eye_m)
    if np.linalg.norm(np.cross(view, [0.0, 1.0, 0.0])) < 1e-6:
        raise ScenarioError(f"{where}: start.target_m: expected a point away from start.eye_m, not straight "
                            f"along the world y axis, got {list(s.start.target_m)}")


#: Berry's navigation around an unknown object (a free camera, rendered; no holder).
METRICS = ("centre_error_max_px", "size_error_max_ratio", "centre_error_final_px", "travel_angle_deg",
           "distance_variation_ratio", "features_lost_frames", "frames", "sim_time_s", "wall_time_s", "realtime_factor", "renderer")

MESH_LATITUDES, MESH_LONGITUDES = 32, 64


# --- the unknown object ----------------------------------------------------------------------
@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoid with its axes along the world's: centre (3,) and semi-axes (3,), metres."""

    centre: np.ndarray
    semi_axes: np.ndarray

    def mesh(self, n_lat: int = MESH_LATITUDES, n_lon: int = MESH_LONGITUDES):
        """Vertices (m, 3) in the body frame (origin at the centre), triangle indices (flat list,
        counter-clockwise seen from outside) and unit normals of a UV sphere scaled to it."""
        th = np.linspace(0.0, np.pi, n_lat + 1)
        ph = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)
        T, P = np.meshgrid(th, ph, indexing="ij")
        unit = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
        normals = unit / self.semi_axes
        indices = []
        for i in range(n_lat):
            for j in range(n_lon):
                p, q = i * n_lon + j, i * n_lon + (j + 1) % n_lon
                r, t = p + n_lon, q + n_lon
                if i > 0:               # row 0 starts at the pole: only one triangle per cell
                    indices += [p, r, q]
                if i < n_lat - 1:
                    indices += [q, r, t]
        return unit * self.semi_axes, indices, normals / np.linalg.norm(normals, axis=1, keepdims=True)

    def image_extents(self, cMw: np.ndarray, angles) -> np.ndarray:
        """Exact [lo, hi] of t = x cos(angle) + y sin(angle) over its image (normalized) seen from
        cMw, per angle (k, 2).

        The image is the conic with dual C* = P Q* P^T (P = cMw[:3], Q* = T diag(a^2, b^2, c^2, -1)
        T^T the dual quadric); the lines n . x = t tangent to it, n = (cos, sin), solve
        C33 t^2 - 2 (c3 . n) t + n^T C n = 0 (c3 = C[:2, 2]): t = (c3 . n -+ sqrt(disc)) / C33.
        """
        T = homogeneous(np.diag(self.semi_axes), self.centre)
        C = cMw[:3] @ T @ np.diag([1.0, 1.0, 1.0, -1.0]) @ T.T @ cMw[:3].T
        out = []
        for angle in angles:
            n = np.array([math.cos(angle), math.sin(angle)])
            b = C[:2, 2] @ n
            half = math.sqrt(max(b * b - C[2, 2] * (n @ C[:2, :2] @ n), 0.0)) / abs(C[2, 2])
            out.append([b / C[2, 2] - half, b / C[2, 2] + half])
        return np.array(out)

    def image(self, cMw: np.ndarray, beta: float) -> np.ndarray:
        """Exact s = (x_c, y_c, L_L) of its image seen from cMw (normalized): the centre of the box
        that frames it and the length of its projection on the axis at angle beta."""
        (x0, x1), (y0, y1), (t0, t1) = self.image_extents(cMw, (0.0, math.pi / 2, beta))
        return np.array([(x0 + x1) / 2, (y0 + y1) / 2, t1 - t0])


def place_object(scene: Scene, section, source: str) -> Ellipsoid:
    """The object resting on the organ below position_m, its lowest point sink_m into the tissue.

    Raises a ScenarioError when nothing is there, or when the tissue rises above the object's
    equator under its rim (the organ would hide its outline)."""
    a, b, c = section.semi_axes_m
    x, y = section.position_m
    rays = [(0.0, 0.0)] + [(a * math.cos(k * math.pi / 4), b * math.sin(k * math.pi / 4)) for k in range(8)]
    top = np.array([[x + dx, y + dy, 1.0] for dx, dy in rays])
    hits, _ = scene.ray_cast_batch(top, top - [0.0, 0.0, 2.0])
    if np.isnan(hits[0, 2]):
        raise ScenarioError(f"{source}: object.position_m: expected a point above the organ, got [{x:g}, {y:g}]")
    centre = np.array([x, y, hits[0, 2] + c - section.sink_m])
    if np.nanmax(hits[1:, 2], initial=-np.inf) >= centre[2]:
        raise ScenarioError(f"{source}: object.position_m: expected tissue flat enough that the object's rim "
                            f"stays above it, got [{x:g}, {y:g}]")
    return Ellipsoid(centre, np.array(section.semi_axes_m))


def add_object(scene: Scene, obj: Ellipsoid, rgb) -> int:
    """A visual-only body (ray casts pass through it) with the object's mesh, at its centre."""
    vertices, indices, normals = obj.mesh()
    return scene.add_mesh(vertices, indices, normals, [*rgb, 1.0], obj.centre.tolist())


# --- vision ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Detection:
    """What vision reports on one frame: the object's box (None when lost) and why."""

    box: BoundingBox | None
    status: str          # "found", "none", "too small", "cut by the border"


def detect_object(rgb: np.ndarray, vision, intr: Intrinsics, beta: float) -> Detection:
    """The largest HSV-thresholded component (OpenCV H 0-179, S and V 0-255) as a bounding box.

    Lost when there is none, when it has fewer than min_area_px pixels, or when it touches the
    image border (its box would be the border's, not the object's)."""
    mask = cv2.inRange(cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV), vision.hsv_low, vision.hsv_high)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n < 2:
        return Detection(None, "none")
    k = 1 + int(stats[1:, cv2.CC_STAT_AREA].argmax())
    x, y, w, h, area = stats[k]
    if area < vision.min_area_px:
        return Detection(None, "too small")
    if x == 0 or y == 0 or x + w == intr.width or y + h == intr.height:
        return Detection(None, "cut by the border")
    return Detection(bounding_box_from_mask(labels == k, intr, beta), "found")


# --- control ---------------------------------------------------------------------------------
def equilibrium_interaction(L_star: float, z_star: float) -> np.ndarray:
    """Berry's 3x6 interaction matrix of s = (x_c, y_c, L_L) at s* (normalized; twist [v; w]):
    rows of eq. (1) at x = y = 0 and eq. (3) with z_a* = z_b* = z* (nu_1* = 0, nu_2* = 1/z*),
    alpha* = 0 and Y_S* = 0, as printed before eq. (14)."""
    return np.array([[-1.0 / z_star, 0.0, 0.0, 0.0, -1.0, 0.0],
                     [0.0, -1.0 / z_star, 0.0, 1.0, 0.0, 0.0],
                     [0.0, 0.0, L_star / z_star, 0.0, 0.0, 0.0]])


def twist_basis(z_star: float) -> np.ndarray:
    """6x5 H: v_c = H u for u = (v_x, v_y, v_z, z* w_x, z* w_y), all m/s (Omega_z = 0)."""
    H = np.zeros((6, 5))
    H[[0, 1, 2], [0, 1, 2]] = 1.0
    H[[3, 4], [3, 4]] = 1.0 / z_star
    return H


def projection_angle(velocity: np.ndarray, axis: str) -> float:
    """beta in [0, pi) of the axis Delta (an axis: beta and beta + pi are the same):
    orthogonal to the navigation direction in the image, or along it."""
    along = math.atan2(velocity[1], velocity[0])
    return (along + (math.pi / 2 if axis == "orthogonal" else 0.0)) % math.pi


def length_scale_px(intr: Intrinsics, beta: float) -> float:
    """Pixels per normalized unit along the image direction beta."""
    return math.hypot(intr.fx * math.cos(beta), intr.fy * math.sin(beta))


class Berry(Loop):
    """The free camera (plants/free_camera.py), the world, vision and the hybrid law, stepped once
    per frame."""

    def __init__(self, scenario, recorder=None):
        sc = self.scenario = scenario
        cam, ctl, nav = sc.camera, sc.controller, sc.navigation
        super().__init__(sc, 1.0 / cam.rate_hz, recorder)   # one step per frame
        ph = sc.phantom
        self.wMo = homogeneous(rpy_matrix([0.0, 0.0, math.radians(ph.yaw_deg)]), ph.position_m)
        with loading(sc.source, "phantom.organ_mesh"):
            self.scene.load_textured_mesh(resolve(ph.organ_mesh), resolve(ph.organ_texture), self.wMo, collide=True)
        with loading(sc.source, "phantom.cavity_mesh"):
            self.scene.load_textured_mesh(resolve(ph.cavity_mesh), resolve(ph.cavity_texture), self.wMo,
                                          collide=False)
        self.object = place_object(self.scene, sc.object, sc.source)
        add_object(self.scene, self.object, sc.object.rgb)

        self.velocity = np.array(nav.velocity_mps)
        self.beta = projection_angle(self.velocity, nav.axis)
        self.L_star = ctl.desired_size_px / length_scale_px(self.believed_intrinsics, self.beta)
        self.s_star = np.array([0.0, 0.0, self.L_star])
        self.M = equilibrium_interaction(self.L_star, ctl.z_estimate_m)
        self.H = twist_basis(ctl.z_estimate_m)

        self.plant = FreeCamera(look_at(np.array(sc.start.eye_m), np.array(sc.start.target_m)))
        self.controller = NavigationLaw(ctl.gain, ctl.gamma, self.s_star, self.M, self.H, self.velocity, nav.start_s,
                                        self.dt)
        self.detection: Detection | None = None
        self.true_s: list = []           # per delivered frame: exact (x_c, y_c, L_L) of the object (truth)
        self.measured_s: list = []       # per delivered frame: s from vision, nan when lost
        self.features_lost_frames = 0

    @property
    def travelling(self) -> bool:
        return self.t >= self.scenario.navigation.start_s - 1e-9

    def prepare_exposure(self, wMc: np.ndarray) -> dict:
        return {"s": self.object.image(np.linalg.inv(wMc), self.beta)}

    def process(self, frame: Frame) -> None:
        """Vision on a delivered frame; the truth at its exposure goes to the history."""
        self.detection = detect_object(frame.image, self.scenario.vision, self.believed_intrinsics, self.beta)
        found = self.detection.box is not None
        self.features_lost_frames += not found
        self.true_s.append(frame.truth["s"])
        self.measured_s.append(self.detection.box.value if found else np.full(3, np.nan))
        self.measurement = Measurement(frame.stamp, frame.encoders, {"box": self.detection.box.value if found else None},
                                       self.detection)

    def task_metrics(self) -> dict:
        """From the frames' truth (None where undefined)."""
        r, K = self.history, self.intrinsics
        out = {"features_lost_frames": self.features_lost_frames}
        if r.frame_t:
            s = np.array(self.true_s)
            centre_px = np.hypot(K.fx * s[:, 0], K.fy * s[:, 1])
            size_ratio = np.abs(s[:, 2] / self.L_star - 1.0)
            out["centre_error_final_px"] = float(centre_px[-1])
            travel = np.array(r.frame_t) >= self.scenario.navigation.start_s - 1e-9
            if travel.any():
                arm = np.array([M[:3, 3] for M, on in zip(r.wMc, travel) if on]) - self.object.centre
                distance = np.linalg.norm(arm, axis=1)
                cos_angle = arm[0] @ arm[-1] / (distance[0] * distance[-1])
                out.update(centre_error_max_px=float(centre_px[travel].max()),
                           size_error_max_ratio=float(size_ratio[travel].max()),
                           travel_angle_deg=math.degrees(math.acos(min(1.0, cos_angle))),
                           distance_variation_ratio=float(np.ptp(distance) / distance.mean()))
        return out


TASK = Task("berry", {"phantom": BarePhantom, "object": UnknownObject, "camera": Camera, "start": CameraStart,
                    "navigation": Navigation, "controller": BerryController, "vision": HsvRange,
                    "calibration": Calibration, "run": FrameRun, "faults": Faults},
            METRICS, Berry, "surgisim.viz.berry:BerryRecorder", checks=(check_berry,))
