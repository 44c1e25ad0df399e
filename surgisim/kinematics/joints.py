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
    """One explicit Euler step clamped to the position limits.

    Returns (q_next, qdot_applied): a joint driven into a limit stops there and its applied rate
    is what it actually moved.
    """
    q_next = np.clip(q + qdot * dt, lower, upper)
    return q_next, (q_next - q) / dt


def respond(qdot: np.ndarray, qdot_cmd: np.ndarray, dt: float, time_constant: float,
            accel_limit: np.ndarray) -> np.ndarray:
    """The joint rates after one step of a velocity-controlled drive (seed 004, "Manipulator
    model": the velocity-controlled robot H(s)): a first-order lag of time_constant (s) towards
    the command, held over the step (exact at the step's end for any dt: 1 - exp(-dt / tau) of
    the gap; Euler's dt / tau made a 4 ms drive stepped at 2 ms reach 75% in one time constant),
    its acceleration clipped to accel_limit (per joint, units/s^2). time_constant 0 and infinite
    limits give the command itself (an ideal drive)."""
    target = qdot_cmd if time_constant <= 0 else qdot + (qdot_cmd - qdot) * -np.expm1(-dt / time_constant)
    return qdot + np.clip(target - qdot, -accel_limit * dt, accel_limit * dt)


def quantised(q: np.ndarray, resolution: np.ndarray) -> np.ndarray:
    """Joint positions as encoders of this resolution (per joint, rad or m; 0: exact) read them:
    rounded to the nearest count."""
    return np.where(resolution > 0, np.round(q / np.where(resolution > 0, resolution, 1.0)) * resolution, q)
