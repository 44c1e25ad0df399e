"""A random binary excitation of some of a holder's joints, for identifying its loop (seed 003:
Gangloff and de Mathelin identify the robot's dynamics from a pseudo-random binary excitation
before the compensation starts).

Each excited joint's rate command is +rate or -rate, its sign drawn afresh for every control
period (a random binary sequence: flat spectrum up to half the control rate, so the delay and a
lag shorter than a period both show); the other joints are held. The joints wander as a random
walk of rate * period * sqrt(n) after n periods (rad or m): small against the view.
"""
import numpy as np


class Excitation:
    """A controller (parts.py) commanding `rate` (joint units/s) on the joints `axes` of n_joints,
    with signs drawn by rng, one draw per command."""

    def __init__(self, n_joints: int, axes, rate: float, rng: np.random.Generator):
        self.n_joints = n_joints
        self.axes = list(axes)
        self.rate = rate
        self.rng = rng

    def command(self, t: float, measurement, encoders: np.ndarray) -> np.ndarray:
        q_dot = np.zeros(self.n_joints)
        q_dot[self.axes] = self.rate * self.rng.choice((-1.0, 1.0), len(self.axes))
        return q_dot
