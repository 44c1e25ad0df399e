"""Cross-key rules several tasks share, run when a scenario loads (each check(where, scenario)
raises a ScenarioError naming the file and the key). A task's own rules live in its module."""
import math

import numpy as np

from surgisim.errors import ScenarioError


def whole(count: float) -> bool:
    """A count of steps or periods that is a whole number (within 1e-6); an infinite one is not."""
    return math.isfinite(count) and abs(count - round(count)) <= 1e-6


def whole_steps(where: str, key: str, period: float, dt: float) -> None:
    steps = period / dt
    if not whole(steps) or round(steps) < (1 if key.endswith("_hz") else 0):
        raise ScenarioError(f"{where}: {key}: expected a period that is a whole number of run.physics_dt_s "
                            f"({dt:g} s), got {period:g} s")


def check_lens(where: str, c) -> None:
    """A [camera] table's clipping planes in order and its principal point inside the image."""
    if c.far_m <= c.near_m:
        raise ScenarioError(f"{where}: camera.far_m: expected a number > camera.near_m ({c.near_m:g}), got {c.far_m:g}")
    for key, value, size in (("camera.cx", c.cx, c.width), ("camera.cy", c.cy, c.height)):
        if not 0 <= value <= size - 1:
            raise ScenarioError(f"{where}: {key}: expected a principal point inside the image (0 .. {size - 1}), "
                                f"got {value:g}")


def check_loop(where: str, s) -> None:
    """Rules that relate several keys of a task in the rendered loop (runner.Loop)."""
    dt = s.run.physics_dt_s
    whole_steps(where, "camera.rate_hz", 1.0 / s.camera.rate_hz, dt)
    whole_steps(where, "controller.rate_hz", 1.0 / s.controller.rate_hz, dt)
    whole_steps(where, "camera.latency_s", s.camera.latency_s, dt)
    whole_steps(where, "controller.compute_delay_s", s.controller.compute_delay_s, dt)
    check_lens(where, s.camera)
    desired = getattr(s.controller, "desired_px", ())
    if desired and not (0 <= desired[0] <= s.camera.width - 1 and 0 <= desired[1] <= s.camera.height - 1):
        raise ScenarioError(f"{where}: controller.desired_px: expected a pixel inside the "
                            f"{s.camera.width}x{s.camera.height} image, got {list(s.controller.desired_px)}")
    if "laser" in s.sections and s.laser.origin_m == s.laser.aim_m:
        raise ScenarioError(f"{where}: laser.aim_m: expected a point other than laser.origin_m, got {list(s.laser.aim_m)}")
    if s.camera.exposure_s + s.camera.readout_s >= 1.0 / s.camera.rate_hz:
        raise ScenarioError(f"{where}: camera.exposure_s + camera.readout_s: expected less than a camera period "
                            f"({1.0 / s.camera.rate_hz:g} s) together, got {s.camera.exposure_s:g} + "
                            f"{s.camera.readout_s:g} s")
    if "lights" in s.sections and s.camera.exposure_s <= 0:
        raise ScenarioError(f"{where}: camera.exposure_s: expected a time > 0 (the blinking lights are on for one "
                            f"exposure), got {s.camera.exposure_s:g}")
    if s.run.duration_s <= s.camera.latency_s:
        raise ScenarioError(f"{where}: run.duration_s: expected more than camera.latency_s ({s.camera.latency_s:g} s) "
                            f"so that a frame reaches vision, got {s.run.duration_s:g}")
    if s.controller.compute_delay_s >= s.run.duration_s:
        raise ScenarioError(f"{where}: controller.compute_delay_s: expected less than run.duration_s "
                            f"({s.run.duration_s:g} s) so that a command acts, got {s.controller.compute_delay_s:g}")
    for holder in ("robot", "instrument"):
        h = s.sections.get(holder)
        if h is not None and h.drive == "velocity_loop" and h.time_constant_s <= 0:
            raise ScenarioError(f"{where}: {holder}.time_constant_s: expected a number > 0 with {holder}.drive = "
                                f"\"velocity_loop\" (its velocity loop's gain is 1 / time_constant_s), got 0")
    if getattr(s.vision, "max_area_px", 1) < getattr(s.vision, "min_area_px", 0):   # the perception's keys
        raise ScenarioError(f"{where}: vision.max_area_px: expected an integer >= vision.min_area_px "
                            f"({s.vision.min_area_px}), got {s.vision.max_area_px}")


def check_view_distance(where: str, section: str, eye, target) -> None:
    """A camera at [section] eye_m looking at target_m (tasks/krupa.py look_at, which divides the
    view by its length): a distance between them that does not overflow a float."""
    with np.errstate(over="ignore"):
        distance = np.linalg.norm(np.subtract(target, eye))
    if not np.isfinite(distance):
        raise ScenarioError(f"{where}: {section}.target_m: expected a point at a finite distance from {section}.eye_m "
                            f"{list(eye)} (this one overflows a float), got {list(target)}")


def check_fixed_camera(where: str, s) -> None:
    """A laparoscope held still (look_at): a view direction that fixes the image's up."""
    check_view_distance(where, "camera", s.camera.eye_m, s.camera.target_m)
    view = np.subtract(s.camera.target_m, s.camera.eye_m)
    if np.linalg.norm(view) == 0 or np.linalg.norm(np.cross(view, [0.0, 1.0, 0.0])) < 1e-6 * np.linalg.norm(view):
        raise ScenarioError(f"{where}: camera.target_m: expected a point away from camera.eye_m, not straight "
                            f"along the world y axis, got {list(s.camera.target_m)}")


def check_gpc_predictor(where: str, mode: str, predictor: str, key: str) -> None:
    """controller.mode "gpc" reads the disturbance predicted over its whole horizon: the harmonic
    predictor's series (the task's predictor is at key)."""
    if mode == "gpc" and predictor != "harmonic":
        raise ScenarioError(f"{where}: {key}: expected \"harmonic\" with controller.mode = \"gpc\" (the law reads the "
                            f"disturbance predicted over its whole horizon), got {predictor!r}")
