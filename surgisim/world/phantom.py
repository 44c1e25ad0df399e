"""The abdominal phantom: a textured organ mesh lying in a cavity (phantoms/).

The organ and cavity meshes are Wavefront OBJ files with texture coordinates, made by
phantoms/make_phantom.py. Phantom frame o: metres, z up, the organ's base on z = 0. The world
(world/scene.py) loads them; this module reads them back for recordings, and moves the organ
with physiological motion (MovingOrgan: the organ body and what lies on it).
"""
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pinocchio as pin

from surgisim.fields import resolve
from surgisim.world import motion as mo


@dataclass(frozen=True)
class Mesh:
    """Triangle mesh in its own frame: vertices (n, 3) m, triangles (m, 3), uv (n, 2), RGB texture."""

    vertices: np.ndarray
    triangles: np.ndarray
    uv: np.ndarray
    texture: np.ndarray


def load_obj(obj: Path, texture: Path) -> Mesh:
    """Read an OBJ whose faces use matching v/vt indices (as make_phantom.py writes them)."""
    v, vt, f = [], [], []
    for line in obj.read_text().splitlines():
        tag, _, rest = line.partition(" ")
        if tag == "v":
            v.append([float(x) for x in rest.split()])
        elif tag == "vt":
            vt.append([float(x) for x in rest.split()])
        elif tag == "f":
            f.append([int(x.split("/")[0]) - 1 for x in rest.split()])
    rgb = cv2.cvtColor(cv2.imread(str(texture)), cv2.COLOR_BGR2RGB)
    return Mesh(np.array(v), np.array(f), np.array(vt), rgb)


def motion_from_section(section, seed: int, horizon_s: float) -> mo.Motion | None:
    """The world/motion.py model of a [motion] table (sections.OrganMotion), scheduled over
    horizon_s; None when still."""
    step_heart = section.heart_hz > 0

    def rhythm(rate_hz: float, stepped: bool, variability: float) -> mo.Rhythm:
        return mo.Rhythm(rate_hz, section.rate_drift, step=section.rate_step if stepped else 0.0,
                         step_time_s=section.rate_step_s if stepped and section.rate_step else math.inf,
                         cycle_variability=variability)
    breathing = heart = None
    if section.breathing_hz > 0:
        breathing = mo.Breathing(rhythm(section.breathing_hz, not step_heart, section.breathing_period_variability),
                                 section.breathing_pp_m, section.breathing_n, direction=section.breathing_direction,
                                 rotation=math.radians(section.breathing_rotation_deg),
                                 amplitude_variability=section.breathing_depth_variability)
    if step_heart:
        heart = mo.Heartbeat(rhythm(section.heart_hz, True, section.heart_rr_variability), section.heart_pp_m,
                             section.heart_systole_s, section.heart_amplitude_variability, section.heart_rsa,
                             early_probability=section.early_beat_probability)
    profile = resolve(section.profile) if section.profile else None
    if breathing is None and heart is None and profile is None:
        return None
    return mo.make_motion(mo.MotionConfig(breathing, heart, profile, centre=section.centre_m, seed=seed,
                                          horizon_s=horizon_s))


class MovingOrgan:
    """The organ's pose over time, wMo(t) = wMr ramp(rMo(t)), and the bodies that move with it.

    wMr: the rest pose (world, m). The displacement rMo(t) (world/motion.py) is scaled by a
    smoothstep ramp from start_s over ramp_s (0 before: the organ is still; 1 after): the
    translation of its centre, and its rotation's angle about that centre. Bodies attached at their rest pose keep their pose in
    the organ frame. Truth: pose(t) is what the world shows; nothing reads it for control.

    step_s (s, 0: none): the loop's physics step. At a time on its grid (t = n step_s, as the loop
    counts it) the motion is evaluated for AHEAD_STEPS steps at once, one array call in place of
    one per step (world/motion.py's model costs the same for one time or fifty); other times
    (a blurred frame's, the metrics') are evaluated alone.
    """

    AHEAD_STEPS = 50

    def __init__(self, scene, wMr: np.ndarray, motion: mo.Motion | None, start_s: float = 0.0, ramp_s: float = 0.0,
                 step_s: float = 0.0):
        self.scene, self.wMr, self.motion = scene, wMr, motion
        self.start_s, self.ramp_s, self.step_s = start_s, ramp_s, step_s
        self.bodies: list[tuple[int, np.ndarray]] = []   # (body id, rMb)
        self._posed: tuple | None = None                   # (t, wMo) of the last update
        self._ahead: dict = {}                             # {t: (translation, rotation)} on the step grid

    def attach(self, body: int, wMb_rest: np.ndarray) -> None:
        self.bodies.append((body, np.linalg.inv(self.wMr) @ wMb_rest))

    def ramp(self, t: float) -> float:
        if t <= self.start_s:
            return 0.0
        if self.ramp_s <= 0 or t >= self.start_s + self.ramp_s:
            return 1.0
        x = (t - self.start_s) / self.ramp_s
        return x * x * (3.0 - 2.0 * x)

    def displacement(self, t: float) -> np.ndarray:
        """rMo(t), ramped (4x4)."""
        a = self.ramp(t) if self.motion is not None else 0.0
        if a == 0.0:
            return np.eye(4)
        translation, rotation = self._parts(t)
        c = np.asarray(self.motion.centre)
        R = pin.exp3(a * pin.log3(rotation))
        out = np.eye(4)
        out[:3, :3] = R
        out[:3, 3] = a * translation + c - R @ c     # the rotation about the centre, scaled
        return out

    def _parts(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The motion's translation (3,) and rotation (3, 3) at t (see the class docstring)."""
        if t in self._ahead:
            return self._ahead[t]
        n = round(t / self.step_s) if self.step_s > 0 else 0
        if n * self.step_s != t or n == 0:
            p = mo.parts(self.motion, t)
            return p.translation, p.rotation
        times = (n + np.arange(self.AHEAD_STEPS)) * self.step_s
        p = mo.parts(self.motion, times)
        self._ahead = dict(zip(times.tolist(), zip(p.translation, p.rotation)))
        return self._ahead[t]

    def pose(self, t: float) -> np.ndarray:
        """wMo(t); the pose update() last set is reused for its time (truth and the world agree)."""
        if self._posed is not None and self._posed[0] == t:
            return self._posed[1]
        return self.wMr @ self.displacement(t)

    def update(self, organ_body: int, t: float) -> np.ndarray:
        """Pose the organ and its attached bodies for time t; returns wMo(t)."""
        wMo = self.wMr @ self.displacement(t)
        self._posed = (t, wMo)
        self.scene.set_pose(organ_body, wMo)
        for body, rMb in self.bodies:
            self.scene.set_pose(body, wMo @ rMb)
        return wMo
