"""The cable-driven flexible endoscope as a plant: motor setpoints (rad) in, motor encoders out.

The base pose wMb (base z the insertion direction) and the insertion (m) and roll held from the
[endoscope] table; the bending section is driven by two motors through the cable transmission
(kinematics/transmission.py: backlash, dead zone, compliance). The motors are position-servoed,
ideally: a setpoint is where the motor is once it has reached the plant, and the bending it gives,
held at the section's stop (theta at most the URDF's limit, continuum.py within_stop; the motors
turn on past it, no stall modelled), poses PyBullet's chain (continuum.py joint_values). The camera
at the tip is posed by Pinocchio's model of the same URDF.

joint_limit_violations counts the physics steps at whose end the configuration (insertion, roll,
bending plane, bending) lies beyond the URDF's joint limits (kinematics/joints.py beyond_position):
zero while the stop holds. The motors have no rate limit (ideal servos, a setpoint is reached
within its step), so there is no velocity limit to count.
"""
import contextlib
import math

import numpy as np

from surgisim.errors import ScenarioError, loading
from surgisim.fields import resolve
from surgisim.kinematics.continuum import FlexibleEndoscope, within_stop
from surgisim.kinematics.joints import beyond_position
from surgisim.kinematics.transmission import CableDrive, CableTransmission
from surgisim.linalg import homogeneous, rpy_matrix


def transmission(section) -> CableTransmission:
    """The [transmission] table's truth."""
    return CableTransmission(section.cable_radius_m, section.pulley_radius_m, section.backlash_rad,
                             section.dead_zone_rad, section.compliance)


class CableEndoscope:
    """seed: where in the play each cable starts, with cables.initial_play "drawn" (its own random
    stream of the seed)."""

    inputs = 2      # a command's length: the two motors' angles (rad)

    def __init__(self, scene, source: str, endoscope, cables, seed: int = 0):
        self.scene = scene
        self.config = endoscope
        self.wMb = homogeneous(rpy_matrix(np.radians(endoscope.base_rpy_deg)), endoscope.base_xyz)
        urdf = resolve(endoscope.urdf)
        with loading(source, "endoscope.urdf"):
            self.robot, self.links = scene.load_robot(urdf, self.wMb)
            self.model = FlexibleEndoscope(urdf, self.wMb)
        held = {"insertion_m": (self.model.lower[0], self.model.upper[0]),
                "roll_deg": tuple(np.degrees([self.model.lower[1], self.model.upper[1]]))}
        for key, (lo, hi) in held.items():
            if not lo <= getattr(endoscope, key) <= hi:
                raise ScenarioError(f"{source}: endoscope.{key}: expected a value within the URDF's joint limits "
                                    f"{lo:.4g} .. {hi:.4g}, got {getattr(endoscope, key):g}")
        self.params = transmission(cables)
        self.motors = np.array(endoscope.motors0_rad)
        play = (np.random.default_rng([seed, 0x91A7]).uniform(-0.5, 0.5, 2) * self.params.backlash
                if cables.initial_play == "drawn" else np.zeros(2))
        self.drive = CableDrive(self.params, self.motors, play)
        self.joint_limit_violations = 0      # physics steps (see the module docstring)
        self.command(self.motors)

    def controls(self, bend: np.ndarray | None = None) -> np.ndarray:
        """x = (insertion, roll, bend_x, bend_y), the true bending by default."""
        bend = self.bend if bend is None else bend
        return np.array([self.config.insertion_m, math.radians(self.config.roll_deg), *bend])

    def encoders(self) -> np.ndarray:
        return self.motors.copy()

    def camera_pose(self) -> np.ndarray:
        return self.model.tool_pose(self.controls())

    @contextlib.contextmanager
    def ahead(self, s: float):
        """The endoscope as it will be s seconds on: as it is (nothing moves between setpoints)."""
        yield

    def command(self, motors: np.ndarray | None) -> None:
        if motors is not None:
            self.motors = motors
        self.bend = within_stop(self.drive(self.motors), self.model.theta_max)
        self.scene.set_joints(self.robot, self.model.joint_values(self.controls()))

    def advance(self, dt: float) -> None:
        """Nothing moves between setpoints (ideal position servos); the configuration is checked
        against the joint limits."""
        self.joint_limit_violations += beyond_position(self.model.configuration(self.controls()),
                                                       self.model.lower, self.model.upper)
