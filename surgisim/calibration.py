"""Calibration beliefs: what the controllers are told about the camera, the robot and the loop,
set apart from the truth by the [calibration] table (sections.py Calibration).

Each key is the size of one error; its direction is drawn per run from run.seed: a sign for a
scalar, a direction uniform on the sphere for a translation, an axis uniform on the sphere for a
rotation (of the stated angle). A sweep over seeds thus samples the directions at a stated size,
and a sweep over a key draws the headline metric against that size (docs/calibration.md). The
draws come from their own stream of the seed, in a fixed order, so that they do not move the
motion's or the image noise's draws, and one error's draw does not depend on which others a task
uses. scale multiplies every size (0: the truth itself, an ideal calibration); signs "plus" or
"minus" fixes the scalar errors' signs (the draws are made all the same, so the directions of the
rigid errors do not change).

A rigid error E (4x4) acts on the right of the true pose: believed M = M_true E, E's translation
in the frame M names (m), its rotation about an axis of that frame. The registration error is the
camera's pose relative to the robot: the hand-eye transform of a camera on the holder (tool frame
to camera), or a fixed camera's pose in the robot's (world) frame. The trocar error is the
holder's base: the trocar frame the Pinocchio model is placed by (wMt). The tool length error is
the instrument's: its tool frame (the tip) as believed lies that far along the true one's z (the
shaft); a camera on the holder has it in its registration. The timestamp jitter is not drawn
here: it is the standard deviation of each frame's stamp error, drawn per frame by the
acquisition (camera/acquisition.py) from the seed's stream STAMP_STREAM.
"""
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from surgisim.camera.model import Intrinsics
from surgisim.linalg import homogeneous

STREAM = 0xCA11B   # the seed's stream for calibration draws (np.random.SeedSequence entropy)
STAMP_STREAM = 0x57A4   # the seed's stream for the frames' timestamp errors


@dataclass(frozen=True)
class Errors:
    """The errors of one run's calibration (each 0 / identity for the truth)."""

    focal: float = 0.0                                       # believed fx = fx (1 + focal), fy likewise
    principal_px: np.ndarray = field(default_factory=lambda: np.zeros(2))   # believed (cx, cy) = true + this
    registration: np.ndarray = field(default_factory=lambda: np.eye(4))     # believed camera pose = true E
    trocar: np.ndarray = field(default_factory=lambda: np.eye(4))           # believed wMt = wMt E
    delay_periods: int = 0                                   # believed delay = true + this many control periods
    lag: float = 0.0                                         # believed time constant = true (1 + lag)
    led_m: np.ndarray = field(default_factory=lambda: np.zeros(3))          # believed LED offsets = true + this
    backlash: float = 0.0                                    # believed backlash = true (1 + backlash)
    tool_length_m: float = 0.0                               # the believed tool frame this far along the true one's z
    timestamp_jitter_s: float = 0.0                          # each frame's stamp = its exposure time + N(0, this^2)


def draw(table, seed: int) -> Errors:
    """The errors of the [calibration] table `table` (sections.Calibration) for run.seed; none
    (the truth) when the task has no such table (table None)."""
    if table is None:
        return Errors()
    rng = np.random.default_rng([seed, STREAM])
    s = table.scale

    def sign() -> float:
        drawn = float(rng.choice((-1.0, 1.0)))
        return {"drawn": drawn, "plus": 1.0, "minus": -1.0}[table.signs]

    def unit(n: int) -> np.ndarray:
        v = rng.standard_normal(n)
        return v / np.linalg.norm(v)

    def rigid(metres: float, degrees: float) -> np.ndarray:
        t, axis = unit(3), unit(3)
        return homogeneous(pin.exp3(axis * np.radians(s * degrees)), s * metres * t)

    return Errors(focal=s * table.focal_error * sign(),
                  principal_px=s * table.principal_point_error_px * unit(2),
                  registration=rigid(table.registration_error_m, table.registration_error_deg),
                  trocar=rigid(table.trocar_error_m, table.trocar_error_deg),
                  delay_periods=int(round(s * table.delay_error_periods)) * int(sign()),
                  lag=s * table.lag_error * sign(),
                  led_m=s * table.led_error_m * np.array([sign() for _ in range(3)]),
                  backlash=s * table.backlash_error * sign(),
                  tool_length_m=s * table.tool_length_error_m * sign(),
                  timestamp_jitter_s=s * table.timestamp_jitter_s)


def intrinsics(true: Intrinsics, e: Errors) -> Intrinsics:
    """The intrinsics the controller believes (the image size is known exactly)."""
    return replace(true, fx=true.fx * (1.0 + e.focal), fy=true.fy * (1.0 + e.focal),
                   cx=true.cx + e.principal_px[0], cy=true.cy + e.principal_px[1])


def relative(true: float, error: float) -> float:
    """A positive quantity as believed: true (1 + error), at least 0 (a scale over 1 can ask for
    more than the whole of it)."""
    return true * max(0.0, 1.0 + error)


def delay_s(true_s: float, period_s: float, e: Errors) -> float:
    """The compute delay the controller believes: the true one off by whole control periods, at
    least 0 (a belief of no delay when the error would make it negative)."""
    return max(0.0, true_s + e.delay_periods * period_s)
