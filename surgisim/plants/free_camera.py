"""A free-flying camera as a plant: its twist [v; w] (camera frame, m/s and rad/s) in, its
odometry out (the commanded translation integrated along its own x and y axes, m, as a robot
knows its own motion). Each physics step moves wMc <- wMc exp(v_c dt) (Pinocchio's exp6)."""
import contextlib

import numpy as np
import pinocchio as pin


class FreeCamera:
    inputs = 6      # a command's length: the camera's twist (v m/s, w rad/s; camera frame)

    def __init__(self, wMc: np.ndarray):
        self.wMc = wMc
        self.twist = np.zeros(6)
        self.odometry = np.zeros(2)
        self.drive_speed = 1.0      # the fraction of the commanded twist it moves at (a stall: faults.py)

    def encoders(self) -> np.ndarray:
        return self.odometry.copy()

    def camera_pose(self) -> np.ndarray:
        return self.wMc

    @contextlib.contextmanager
    def ahead(self, s: float):
        """The camera as it will be s seconds on at the twist it has (a blurred frame's renders)."""
        now = self.wMc
        self.wMc = now @ pin.exp6(pin.Motion(self.twist * self.drive_speed * s)).homogeneous
        try:
            yield
        finally:
            self.wMc = now

    def command(self, twist: np.ndarray | None) -> None:
        self.twist = np.zeros(6) if twist is None else twist

    def advance(self, dt: float) -> None:
        twist = self.twist * self.drive_speed
        self.wMc = self.wMc @ pin.exp6(pin.Motion(twist * dt)).homogeneous
        self.odometry = self.odometry + twist[:2] * dt
