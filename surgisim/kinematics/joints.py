"""Joint-space actuation limits: velocity saturation and position limits."""
import numpy as np


def saturate(qdot: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    """Scale the whole rate vector so that no joint exceeds its velocity limit (keeps direction)."""
    ratio = np.max(np.abs(qdot) / vmax)
    return qdot / ratio if ratio > 1.0 else qdot


def integrate(q: np.ndarray, qdot: np.ndarray, dt: float, lower: np.ndarray, upper: np.ndarray):
    """One explicit Euler step clamped to the position limits.

    Returns (q_next, qdot_applied): a joint driven into a limit stops there and its applied rate
    is what it actually moved.
    """
    q_next = np.clip(q + qdot * dt, lower, upper)
    return q_next, (q_next - q) / dt
