"""Light sources seen by the camera: a laser pointer's spot, specular-like distractors.

The laser is a ray from a fixed origin toward an aim point (world frame, metres). Its spot is
where the ray first hits a collidable body (the organ, or the cavity wall around it), found by
ray cast, and is drawn as a
flat bright disc on the tangent plane there, lifted just enough (ray casts under its rim) that
the curved tissue does not hide part of it. The spot's ground truth is that disc's centre, which
lies within the lift (a fraction of a millimetre) of the surface point. Distractors are bright shapes that a plain threshold would pick
too: a specular streak is long and thin, so a shape test rejects it.
"""
from dataclasses import dataclass

import numpy as np

from surgisim.linalg import homogeneous
from surgisim.world.scene import Scene

SPOT_RGBA = (0.9, 1.0, 0.9, 1.0)
HIGHLIGHT_RGBA = (1.0, 1.0, 1.0, 1.0)
# Clearance above the tissue so a drawn marker does not z-fight with it, metres.
CLEARANCE = 5e-5


def surface_frame(point: np.ndarray, normal: np.ndarray, heading: np.ndarray, lift: float = CLEARANCE) -> np.ndarray:
    """Pose whose z is the surface normal, x the heading projected on the tangent plane, origin
    lifted by `lift` along the normal."""
    z = normal / np.linalg.norm(normal)
    x = heading - np.dot(heading, z) * z
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return homogeneous(np.column_stack([x, np.cross(z, x), z]), point + lift * z)


def clearing_lift(scene: Scene, wMs: np.ndarray, radius: float, samples: int = 12) -> float:
    """Lift (m) that puts a disc of this radius, posed by wMs on a surface, above the surface
    everywhere under its rim: the highest surface point under the rim, plus the clearance."""
    a = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    rim = wMs[:3, 3] + radius * (np.outer(np.cos(a), wMs[:3, 0]) + np.outer(np.sin(a), wMs[:3, 1]))
    n = wMs[:3, 2]
    hits = scene.ray_cast_batch(rim + 0.005 * n, rim - 0.005 * n)
    heights = (hits - wMs[:3, 3]) @ n
    return CLEARANCE + max(0.0, float(np.nanmax(heights, initial=0.0)))


@dataclass(frozen=True)
class LaserSpot:
    """The drawn spot's centre in the world (m): the spot's ground truth."""

    point: np.ndarray


class LaserPointer:
    """A laser fixed in space whose spot is drawn where its ray meets the organ."""

    def __init__(self, scene: Scene, origin, aim, spot_radius: float):
        self.scene = scene
        self.origin = np.asarray(origin, dtype=float)
        self.aim_at(aim)
        self.radius = spot_radius
        self.body = scene.add_marker("disc", (spot_radius,), SPOT_RGBA)
        self.spot: LaserSpot | None = None

    def aim_at(self, aim) -> None:
        """Point the laser at a world point (it is re-cast at the next update)."""
        d = np.asarray(aim, dtype=float) - self.origin
        if not np.linalg.norm(d) > 0:
            raise ValueError("the laser's aim point must differ from its origin")
        self.direction = d / np.linalg.norm(d)

    def update(self) -> LaserSpot | None:
        """Ray-cast the beam (1 m long) and move the drawn spot; None if it hits nothing."""
        hit = self.scene.ray_cast(self.origin, self.origin + self.direction)
        if hit is None:
            self.spot = None
            self.scene.set_pose(self.body, homogeneous(np.eye(3), [0.0, 0.0, -10.0]))
        else:
            point, normal = hit
            lift = clearing_lift(self.scene, surface_frame(point, normal, self.direction, 0.0), self.radius)
            wMs = surface_frame(point, normal, self.direction, lift)
            self.spot = LaserSpot(wMs[:3, 3])
            self.scene.set_pose(self.body, wMs)
        return self.spot


def add_specular_highlight(scene: Scene, x: float, y: float, heading: float, size: tuple) -> np.ndarray | None:
    """Drop a bright streak (length, width in metres) onto the surface below world (x, y).

    heading (rad) orients its length in the world xy plane. Returns its pose on the surface, or
    None when nothing lies below (x, y).
    """
    hit = scene.ray_cast(np.array([x, y, 1.0]), np.array([x, y, -1.0]))
    if hit is None:
        return None
    body = scene.add_marker("box", (size[0], size[1], 1e-4), HIGHLIGHT_RGBA)
    wMh = surface_frame(hit[0], hit[1], np.array([np.cos(heading), np.sin(heading), 0.0]))
    scene.set_pose(body, wMh)
    return wMh
