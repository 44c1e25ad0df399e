"""Light sources seen by the camera: laser spots, blinking markers, and distractors (specular
streaks, bright tissue patches, lights flashing on their own clock).

A laser is a ray (world frame, metres): fixed in space, or a fibre on the instrument. Its spot is
where the ray first hits a collidable body (the organ, or the cavity wall around it), found by
ray cast, and is drawn as a flat bright disc on the tangent plane there, lifted just enough (ray
casts under its rim) that the curved tissue does not hide part of it. The spot's ground truth is that disc's centre, which
lies within the lift (a fraction of a millimetre) of the surface point; a laser that is off draws
no spot, its rim is not cast, and its truth is the surface point lifted by the clearance alone. Distractors are bright
shapes that a plain threshold would pick too: a specular streak is long and thin (a shape test
rejects it); a pale patch is static and a flasher keeps its own clock (the blink filter rejects
them).
"""
from dataclasses import dataclass

import numpy as np

from surgisim.linalg import cross3, frame, homogeneous, norm3
from surgisim.world.scene import Scene

SPOT_RGBA = (0.9, 1.0, 0.9, 1.0)
HIGHLIGHT_RGBA = (1.0, 1.0, 1.0, 1.0)
PATCH_RGBA = (0.95, 0.9, 0.85, 1.0)
FLASHER_RGBA = (1.0, 0.95, 0.8, 1.0)
_AWAY = homogeneous(np.eye(3), [0.0, 0.0, -10.0])
# Clearance above the tissue so a drawn marker does not z-fight with it, metres.
CLEARANCE = 5e-5


def surface_frame(point: np.ndarray, normal: np.ndarray, heading: np.ndarray, lift: float = CLEARANCE) -> np.ndarray:
    """Pose whose z is the surface normal, x the heading projected on the tangent plane, origin
    lifted by `lift` along the normal."""
    z = normal / norm3(normal)
    x = heading - (heading @ z) * z
    if norm3(x) < 1e-9:
        x = cross3(z, [0.0, 1.0, 0.0])
    x = x / norm3(x)
    return frame(x, cross3(z, x), z, point + lift * z)


_RIM = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
_RIM_COS, _RIM_SIN = np.cos(_RIM), np.sin(_RIM)


def clearing_lifts(scene: Scene, poses: list, radii: list) -> list[float]:
    """Lift (m) for each disc, of radius radii[k] posed by poses[k] on a surface, that puts it
    above the surface everywhere under its rim: the highest surface point under 12 points of the
    rim, plus the clearance. One batch of ray casts for all discs."""
    P, n = np.array(poses), len(_RIM)
    rims = (P[:, None, :3, 3] + np.array(radii)[:, None, None] * (_RIM_COS[:, None] * P[:, None, :3, 0]
                                                                 + _RIM_SIN[:, None] * P[:, None, :3, 1])).reshape(-1, 3)
    normals = np.repeat(P[:, :3, 2], n, axis=0)
    hits, _ = scene.ray_cast_batch(rims + 0.005 * normals, rims - 0.005 * normals)
    heights = (hits.reshape(len(P), n, 3) - P[:, None, :3, 3]) @ P[:, :3, 2, None]   # above each disc's plane
    return [CLEARANCE + max(0.0, h) for h in np.nanmax(heights[..., 0], axis=1, initial=0.0).tolist()]


class Marker:
    """A visual-only light whose brightness is set per exposure (0: off, hidden).

    The tiny renderer cannot blend a light over the tissue, so a light on for a fraction f of the
    exposure is drawn in its colour scaled by DIM_FLOOR + (1 - DIM_FLOOR) f: from about the
    tissue's brightness (f -> 0) to full brightness (f = 1), never darker than the tissue.
    """

    DIM_FLOOR = 0.4
    HIDDEN = 1e-9         # a level at or below this hides the light

    def __init__(self, scene: Scene, shape: str, size: tuple, rgba: tuple):
        self.scene, self.rgba = scene, np.array(rgba)
        self.body = scene.add_marker(shape, size, rgba)
        self.level = 1.0      # the level its colour is set for (hiding it keeps the colour)
        self.hidden = False   # show posed it away (only show poses a light: it is not posed away twice)

    def show(self, wMb: np.ndarray, level: float) -> None:
        """Place the light at wMb, on for this fraction of the exposure (<= HIDDEN: hidden)."""
        if level <= self.HIDDEN:
            if not self.hidden:
                self.scene.set_pose(self.body, _AWAY)
                self.hidden = True
        else:
            self.scene.set_pose(self.body, wMb)
            self.hidden = False
            if level != self.level:
                scale = self.DIM_FLOOR + (1.0 - self.DIM_FLOOR) * level
                self.scene.client.changeVisualShape(self.body, -1, rgbaColor=[*(self.rgba[:3] * scale), 1.0])
                self.level = level


@dataclass(frozen=True)
class LaserSpot:
    """The spot's centre in the world (m), its ground truth: the drawn disc's; for a laser that is
    off (no disc drawn), the surface point lifted by CLEARANCE."""

    point: np.ndarray


class LaserPointer:
    """A laser fixed in space whose spot is drawn where its ray meets the organ."""

    def __init__(self, scene: Scene, origin, aim, spot_radius: float):
        self.scene = scene
        self.origin = np.asarray(origin, dtype=float)
        self.aim_at(aim)
        self.radius = spot_radius
        self.marker = Marker(scene, "disc", (spot_radius,), SPOT_RGBA)
        self.spot: LaserSpot | None = None

    def aim_at(self, aim) -> None:
        """Point the laser at a world point (it is re-cast at the next update)."""
        d = np.asarray(aim, dtype=float) - self.origin
        if not np.linalg.norm(d) > 0:
            raise ValueError("the laser's aim point must differ from its origin")
        self.direction = d / np.linalg.norm(d)

    def set_ray(self, origin: np.ndarray, direction: np.ndarray) -> None:
        """Move the beam (a fibre on a moving instrument): world origin and unit direction."""
        self.origin, self.direction = origin, direction

    def update(self, level: float = 1.0) -> LaserSpot | None:
        """Ray-cast the beam (1 m long) and draw the spot at this brightness (0: laser off).

        Returns the spot's centre (truth; while off, where it would be drawn on the surface but
        for the rim's lift, a fraction of a millimetre), or None if the beam hits nothing.
        """
        return cast_lasers([self], level)[0]


def cast_lasers(lasers: list[LaserPointer], level: float) -> list[LaserSpot | None]:
    """LaserPointer.update for several beams in one scene, with one batch of ray casts for the
    beams and one for their spots' rims."""
    scene = lasers[0].scene
    points, normals = scene.ray_cast_batch(np.array([laser.origin for laser in lasers]),
                                           np.array([laser.origin + laser.direction for laser in lasers]))
    hit = [k for k in range(len(lasers)) if not np.isnan(points[k, 0])]
    flat = [surface_frame(points[k], normals[k], lasers[k].direction, 0.0) for k in hit]
    drawn = level > Marker.HIDDEN    # an unlit spot is not drawn: lifted by the clearance alone
    lifts = clearing_lifts(scene, flat, [lasers[k].radius for k in hit]) if drawn and hit else [CLEARANCE] * len(hit)
    poses = [None] * len(lasers)
    for k, wMs, lift in zip(hit, flat, lifts):
        wMs[:3, 3] += lift * wMs[:3, 2]              # surface_frame's lift, on the frame made flat
        poses[k] = wMs
    for laser, wMs in zip(lasers, poses):
        laser.spot = None if wMs is None else LaserSpot(wMs[:3, 3])
        laser.marker.show(_AWAY if wMs is None else wMs, 0.0 if wMs is None else level)
    return [laser.spot for laser in lasers]


def on_fraction(t0: float, t1: float, period: float, phase: float = 0.0, on_s: float | None = None) -> float:
    """Fraction of [t0, t1] (s) that a pulse train is on: on for on_s (half the period by default)
    from the start of each period, periods counted from phase. At the instant t0 when t1 == t0."""
    on_s = period / 2 if on_s is None else on_s

    def on_time(t):
        n, r = divmod(t - phase, period)
        return n * on_s + min(r, on_s)

    if t1 <= t0:
        return 1.0 if (t0 - phase) % period < on_s else 0.0
    fraction = (on_time(t1) - on_time(t0)) / (t1 - t0)
    return 0.0 if fraction < 1e-9 else min(fraction, 1.0)  # no rounding residue either way


def _drop_on_surface(scene: Scene, x: float, y: float, heading: float = 0.0) -> np.ndarray | None:
    """Pose on the first surface below world (x, y), z along its normal; None if nothing is there."""
    hit = scene.ray_cast(np.array([x, y, 1.0]), np.array([x, y, -1.0]))
    if hit is None:
        return None
    return surface_frame(hit[0], hit[1], np.array([np.cos(heading), np.sin(heading), 0.0]))


class Flasher:
    """A light on the tissue blinking on its own clock (another device's LED): square wave, 50% duty."""

    def __init__(self, marker: Marker, wMb: np.ndarray, frequency_hz: float):
        self.marker, self.wMb, self.period = marker, wMb, 1.0 / frequency_hz
        self.point = wMb[:3, 3]

    @classmethod
    def on_surface(cls, scene: Scene, x: float, y: float, frequency_hz: float, radius: float = 0.001):
        wMb = _drop_on_surface(scene, x, y)
        return None if wMb is None else cls(Marker(scene, "disc", (radius,), FLASHER_RGBA), wMb, frequency_hz)

    def expose(self, t0: float, t1: float) -> float:
        """Set the brightness seen by an exposure over [t0, t1]; returns that fraction."""
        level = on_fraction(t0, t1, self.period)
        self.marker.show(self.wMb, level)
        return level


@dataclass(frozen=True)
class Placed:
    """A mark placed on the tissue: its body and its pose (world, m) when placed."""

    body: int
    wMb: np.ndarray


def add_patch(scene: Scene, x: float, y: float, radius: float, rgba: tuple) -> Placed | None:
    """A round patch of colour on the tissue below world (x, y) (a painted landmark), or None when
    nothing lies below."""
    wMb = _drop_on_surface(scene, x, y)
    if wMb is None:
        return None
    wMb = surface_frame(wMb[:3, 3], wMb[:3, 2], wMb[:3, 0], clearing_lifts(scene, [wMb], [radius])[0])
    marker = Marker(scene, "disc", (radius,), rgba)
    marker.show(wMb, 1.0)
    return Placed(marker.body, wMb)


def add_bright_patch(scene: Scene, x: float, y: float, radius: float) -> Placed | None:
    """A pale round patch on the tissue (bright, spot-like, but never blinking)."""
    return add_patch(scene, x, y, radius, PATCH_RGBA)


def add_specular_highlight(scene: Scene, x: float, y: float, heading: float, size: tuple) -> Placed | None:
    """Drop a bright streak (length, width in metres) onto the surface below world (x, y).

    heading (rad) orients its length in the world xy plane. None when nothing lies below (x, y).
    """
    wMh = _drop_on_surface(scene, x, y, heading)
    if wMh is None:
        return None
    body = scene.add_marker("box", (size[0], size[1], 1e-4), HIGHLIGHT_RGBA)
    scene.set_pose(body, wMh)
    return Placed(body, wMh)
