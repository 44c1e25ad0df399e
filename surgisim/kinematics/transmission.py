"""Cable transmission of the flexible endoscope: two motors, four cables, backlash, dead zone.

Four cables run along the bending section at radius d from its axis, at sigma_i = 0, 90, 180 and
270 degrees from the shaft's x axis. Bending u = (bend_x, bend_y) = (theta cos phi, theta sin phi)
changes cable i's length by dl_i = -d theta cos(phi - sigma_i) = -d (u_x cos sigma_i + u_y sin sigma_i)
(Webster & Jones 2010; dl < 0 shortens). Motor 1 winds the antagonistic pair (0, 180 degrees) on
a pulley of radius r: turning it by q_1 shortens cable 0 by r q_1 and pays cable 2 out as much;
motor 2 drives the pair (90, 270 degrees). Ideal cables thus give u = (r / d) q: motor 1 bends
towards +x, motor 2 towards +y. Motor positions are rad (r in m/rad); with r = 1 they are metres
of cable.

The bending the endoscope gets goes through what real drives add (seed 003, "Breathing motion
compensation with a flexible endoscope": backlashes, dead zones; Ott et al.), per motor:
    motor q -> backlash (deadband of width b, the only state) -> dead zone (threshold delta)
            -> cables -> bending, scaled by 1 / (1 + compliance).
The compliance is a static spring model: cable (axial stiffness k_c) in series with the section
(bending stiffness K_b): the pulled cable's tension k_c (r q - d u) balances K_b u / d, so
u = (r / d) q / (1 + K_b / (k_c d^2)), compliance = K_b / (k_c d^2) (0: inextensible cables).
It has no rate dependence, so the backlash stays the transmission's only state. The controller
commands motors and reads motor encoders; the bending here is ground truth it never sees.
"""
from dataclasses import dataclass

import numpy as np

#: (cos sigma_i, sin sigma_i) of cables 0..3 at sigma_i = 0, 90, 180, 270 degrees around the
#: section's axis, written exactly (np.cos(pi / 2) would couple the pairs by 6e-17).
_DIRECTIONS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
#: Cable displacement per motor position, per unit pulley radius: motor 1 pulls cable 0 and
#: releases cable 2, motor 2 pulls cable 1 and releases cable 3.
_WINDING = -_DIRECTIONS


@dataclass(frozen=True)
class CableTransmission:
    """Transmission parameters. Defaults: a 9 mm endoscope whose backlash costs 4.9 degrees of bending.

    cable_radius   d, distance of the cables from the section's axis (m)
    pulley_radius  r, cable wound per motor radian (m/rad); 1.0 for motors in metres of cable
    backlash       b, deadband width per motor (motor units, rad)
    dead_zone      delta, motor travel from neutral before the cables tighten (motor units, rad)
    compliance     K_b / (k_c d^2), section bending stiffness over cable stiffness (dimensionless)
    """
    cable_radius: float = 0.0035
    pulley_radius: float = 0.006
    backlash: float = 0.05
    dead_zone: float = 0.0
    compliance: float = 0.0

    def __post_init__(self):
        if self.cable_radius <= 0 or self.pulley_radius <= 0:
            raise ValueError("cable_radius and pulley_radius must be > 0")
        if self.backlash < 0 or self.dead_zone < 0 or self.compliance < 0:
            raise ValueError("backlash, dead_zone and compliance must be >= 0")


def cable_displacements(bend, cable_radius: float) -> np.ndarray:
    """dl (4,), m: length change of cables 0..3 for bending (bend_x, bend_y) rad; < 0 shortens."""
    return -cable_radius * (_DIRECTIONS @ np.asarray(bend, dtype=float))


def bending_from_cables(dl, cable_radius: float) -> np.ndarray:
    """(bend_x, bend_y), rad, from the four cables' length changes (m): the least-squares inverse
    of cable_displacements, blind to a change common to all four (the section's compression)."""
    return -(_DIRECTIONS.T @ np.asarray(dl, dtype=float)) / (2.0 * cable_radius)


def cables_from_motors(motors, pulley_radius: float) -> np.ndarray:
    """dl (4,), m: cable length changes for motor positions (q_1, q_2) (rad, r in m/rad)."""
    return pulley_radius * (_WINDING @ np.asarray(motors, dtype=float))


def motors_from_cables(dl, pulley_radius: float) -> np.ndarray:
    """(q_1, q_2) that wind the cables by dl (4,), m: the least-squares inverse of cables_from_motors."""
    return (_WINDING.T @ np.asarray(dl, dtype=float)) / (2.0 * pulley_radius)


def dead_zone(x, threshold: float) -> np.ndarray:
    """Static dead zone: 0 while |x| <= threshold, then x -+ threshold (continuous, slope 1)."""
    x = np.asarray(x, dtype=float)
    return np.sign(x) * np.maximum(np.abs(x) - threshold, 0.0)


def bending_per_motor(params: CableTransmission) -> float:
    """Bending (rad) per motor unit once the backlash and the dead zone are taken up:
    (r / d) / (1 + compliance)."""
    return params.pulley_radius / params.cable_radius / (1.0 + params.compliance)


def backlash_deg(params: CableTransmission) -> float:
    """The backlash in degrees of bending: how far the bending lags on a motor reversal, b times
    bending_per_motor (the vertical width of the motor-to-bending hysteresis loop)."""
    return float(np.degrees(params.backlash * bending_per_motor(params)))


class Backlash:
    """Deadband (play) operator, per channel: the output holds while the input stays within b / 2
    of it and follows at b / 2 behind once the input leaves the band:
        y <- min(max(y, x - b / 2), x + b / 2).
    Its state is its output y (same units as x); a triangle input of amplitude A > b / 2 traces a
    loop of horizontal width b and area b (2 A - b)."""

    def __init__(self, width, output):
        self.width = np.asarray(width, dtype=float)
        self.output = np.array(output, dtype=float)

    def __call__(self, x) -> np.ndarray:
        """Advance to input x; returns the new output (a copy)."""
        half = self.width / 2.0
        x = np.asarray(x, dtype=float)
        self.output = np.minimum(np.maximum(self.output, x - half), x + half)
        return self.output.copy()


class CableDrive:
    """Motor positions -> the endoscope's true bending, through backlash, dead zone, cables and
    compliance. The backlash's output starts at the initial motor positions plus play (rad, each
    within +-backlash / 2; 0: centred)."""

    def __init__(self, params: CableTransmission, motors=(0.0, 0.0), play=(0.0, 0.0)):
        self.params = params
        self.backlash = Backlash(params.backlash, np.asarray(motors, dtype=float) + play)

    def __call__(self, motors) -> np.ndarray:
        """Advance to motor positions (q_1, q_2) (rad); returns (bend_x, bend_y) (rad)."""
        p = self.params
        cables = cables_from_motors(dead_zone(self.backlash(motors), p.dead_zone), p.pulley_radius)
        return bending_from_cables(cables, p.cable_radius) / (1.0 + p.compliance)
