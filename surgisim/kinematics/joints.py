"""Joint-space actuation: the drive's response to rate commands, velocity saturation and position
limits, and the tests of a joint state against those limits."""
import numpy as np

#: How far past a limit a joint must lie to count as beyond it: rounding only (np.clip holds a
#: position exactly at its limit; a rate recovered as (q_next - q) / dt carries rounding of about
#: 1e-16 |q| / dt), far below any physical excursion.
POSITION_TOL = 1e-9   # rad or m
RATE_TOL = 1e-9       # relative to the velocity limit


def saturate(qdot: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    """Scale the whole rate vector so that no joint exceeds its velocity limit (keeps direction)."""
    ratio = np.max(np.abs(qdot) / vmax)
    return qdot / ratio if ratio > 1.0 else qdot


def beyond_position(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether a joint lies outside [lower, upper] by more than POSITION_TOL (rad or m)."""
    return bool(np.any(q < lower - POSITION_TOL) or np.any(q > upper + POSITION_TOL))


def beyond_rate(qdot: np.ndarray, vmax: np.ndarray) -> bool:
    """Whether a joint's rate exceeds its velocity limit by more than RATE_TOL of the limit."""
    return bool(np.any(np.abs(qdot) > vmax * (1.0 + RATE_TOL)))


def integrate(q: np.ndarray, qdot: np.ndarray, dt: float, lower: np.ndarray, upper: np.ndarray):
    """One step at the mean rate qdot over it (units/s), clamped to the position limits.

    Returns (q_next, qdot_applied): a joint driven into a limit stops there and its applied rate
    is what it actually moved.
    """
    q_next = np.clip(q + qdot * dt, lower, upper)
    return q_next, (q_next - q) / dt


def respond(qdot: np.ndarray, qdot_cmd: np.ndarray, dt: float, time_constant: float,
            accel_limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step of a velocity-controlled drive (seed 004, "Manipulator model": the
    velocity-controlled robot H(s)), the command held over it: (the joint rates at the step's
    end, their mean over the step), per joint. A first-order lag of time_constant tau (s) towards
    the command, solved exactly: the rate closes 1 - exp(-dt / tau) of the gap and its mean over
    the step, what the joint moves by, closes 1 - tau (1 - exp(-dt / tau)) / dt of it, for any dt
    (Euler's dt / tau made a 4 ms drive stepped at 2 ms reach 75% in one time constant). Where
    the change would exceed accel_limit (per joint, units/s^2) it is that limit's ramp, whose
    mean is the average of its ends. time_constant 0 and infinite limits give the command itself
    (an ideal drive)."""
    gap = qdot_cmd - qdot
    if time_constant <= 0:
        end, mean = qdot_cmd, qdot_cmd
    else:
        x = dt / time_constant
        end, mean = qdot + gap * -np.expm1(-x), qdot + gap * (1.0 + np.expm1(-x) / x)
    limit = accel_limit * dt
    ramp = np.abs(end - qdot) > limit
    end = np.where(ramp, qdot + np.clip(end - qdot, -limit, limit), end)
    return end, np.where(ramp, (qdot + end) / 2, mean)


class Lag:
    """respond()'s first-order lag as a drive (plants/fulcrum.py), beside axes.VelocityLoop: it
    keeps no state of its own."""

    def __init__(self, time_constant: float, accel_limit: np.ndarray):
        self.time_constant, self.accel_limit = time_constant, accel_limit

    def respond(self, qdot: np.ndarray, qdot_cmd: np.ndarray, dt: float, commit: bool = True):
        return respond(qdot, qdot_cmd, dt, self.time_constant, self.accel_limit)


def quantised(q: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """Joint positions as encoders of this resolution (per joint, rad or m; 0: exact) read them:
    rounded to the nearest count."""
    return np.where(resolution > 0, np.round(q / np.where(resolution > 0, resolution, 1.0)) * resolution, q)
