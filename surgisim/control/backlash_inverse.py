"""Backlash compensation by inverse deadband (Tao & Kokotovic, "Adaptive control of systems with
backlash", Automatica 29(2), 1993): a drive with a deadband of width b follows a command that
reverses only b after the reversal; adding +b/2 while the command rises and -b/2 while it falls
takes the play up at once. The direction changes only once the command has moved back by more
than a tolerance from its last extreme (a hysteresis, so that measurement noise around a still
command does not make the motor jump by b every frame). Before the first move the offset is 0:
the deadband starts centred on the motors. Motor units (rad) throughout; b is an estimate (the
endoscope identifies it: control/endoscope_servo.py), not the true backlash."""
import numpy as np


class BacklashInverse:
    """Motor positions for commanded ones: q + direction * b / 2, per motor."""

    def __init__(self, width, tolerance: float, start):
        self.width, self.tolerance = np.asarray(width, dtype=float), tolerance   # per motor, or one for all
        self.extreme = np.array(start, dtype=float)
        self.direction = np.zeros_like(self.extreme)

    def __call__(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        # while rising, any new maximum moves the extreme on; a reversal needs the tolerance
        rising = q > self.extreme + self.tolerance * (self.direction <= 0)
        falling = q < self.extreme - self.tolerance * (self.direction >= 0)
        self.direction = np.where(rising, 1.0, np.where(falling, -1.0, self.direction))
        self.extreme = np.where(rising | falling, q, self.extreme)   # a new extreme, or a reversal
        return q + self.direction * self.width / 2.0
