"""The task-function control law every servo shares (Espiau, Chaumette & Rives 1992; seed 004
"2D kinematic visual servoing": T_c* = -k L^+ e; seed 003, "Image jacobian or interaction matrix").

e is a task error, L its interaction matrix (e_dot = L v_c, camera twist v_c = [v; w] in the
camera frame). H maps the robot's inputs to that twist (v_c = H u): the identity for a free
camera, the fulcrum holder's feasible-twist basis (kinematics/rcm.py, 6x4) for the laparoscope.
The law returns u = -lambda (L H)^+ e (Moore-Penrose, as ViSP's vpServo; or the transpose variant, -lambda (L H)^T e, which needs no
inverse but decays each mode at its own rate; or "damped", linalg.damped_pinv, exact away from
singularities). Features are objects with value, interaction() and error(desired) (features/point.py
PixelPoint, ViSP's vpBasicFeature shape); task_function stacks them into (e, L) with L at the
current features, the desired ones or their mean (vpServo's CURRENT, DESIRED, MEAN). ViSP's smooth start (vpServo::computeControlLaw(t))
subtracts the initial command, faded with exp(-mu t), so that the velocity starts at zero.
"""
from dataclasses import dataclass

import numpy as np


from surgisim.linalg import damped_pinv

INVERSES = ("pinv", "damped", "transpose")
INTERACTIONS = ("current", "desired", "mean")


def task_function(features, desired, at: str = "current") -> tuple[np.ndarray, np.ndarray]:
    """(e, L): the stacked errors s - s* and interaction matrices of paired features, L at the
    current features, the desired ones, or the mean of both (vpServo::setInteractionMatrixType)."""
    if at not in INTERACTIONS:
        raise ValueError(f"at: expected one of {INTERACTIONS}, got {at!r}")
    e = np.concatenate([f.error(d) for f, d in zip(features, desired)])
    if at == "current":
        L = [f.interaction() for f in features]
    elif at == "desired":
        L = [d.interaction() for d in desired]
    else:
        L = [0.5 * (f.interaction() + d.interaction()) for f, d in zip(features, desired)]
    return e, np.vstack(L)


def actuated(L: np.ndarray, H: np.ndarray | None) -> np.ndarray:
    """The task Jacobian in the robot's inputs, L H (L itself for a free camera)."""
    return L if H is None else L @ H


def servo_velocity(e: np.ndarray, L: np.ndarray, gain: float, H: np.ndarray | None = None,
                   inverse: str = "pinv") -> np.ndarray:
    """u = -gain (L H)^+ e; -gain (L H)^T e with inverse="transpose"; the damped inverse with
    inverse="damped"."""
    J = actuated(L, H)
    if inverse == "transpose":
        return -gain * J.T @ e
    if inverse == "damped":
        return -gain * damped_pinv(J) @ e
    if inverse != "pinv":
        raise ValueError(f"inverse: expected one of {INVERSES}, got {inverse!r}")
    return -gain * np.linalg.pinv(J) @ e


@dataclass(frozen=True)
class SmoothStart:
    """v(t) = v_task(t) - exp(-mu t) v_task(0): starts from zero, joins the plain law after a few
    1/mu (ViSP, vpServo::computeControlLaw(t, e_dot_init)); mu in 1/s."""

    mu: float

    def __call__(self, v: np.ndarray, v0: np.ndarray, t: float) -> np.ndarray:
        return v - np.exp(-self.mu * t) * v0
