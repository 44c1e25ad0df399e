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

ViSP parity (vpServo, vpSimulatorCamera, ViSP 3.5): pinv(J, rcond) drops singular values below
rcond times the largest (vpMatrix::pseudoInverse's svThreshold, 1e-6 in vpServo; numpy's default
keeps down to ~1e-15); saturate_twist scales a camera twist down as a whole when a component
exceeds its limit (vpRobot::saturateVelocities, which vpSimulatorCamera::setVelocity applies with
1 m/s and 90 deg/s); SmoothStart(form="visp") is vpServo::computeControlLaw(t)'s formula,
v = -lambda(e1) e1 + lambda(e1) e1(0) exp(-mu t), the initial term at the current gain.
"""
from dataclasses import dataclass

import numpy as np


from surgisim.linalg import damped_pinv

INVERSES = ("pinv", "damped", "transpose")
INTERACTIONS = ("current", "desired", "mean")
SMOOTH_START_FORMS = ("initial", "visp")
#: vpServo's pseudo-inverse cut-off (vpServo::setPseudoInverseThreshold's default), relative.
PINV_RCOND = 1e-6


def pinv(J: np.ndarray, rcond: float | None = None) -> np.ndarray:
    """Moore-Penrose pseudo-inverse keeping the singular values above rcond times the largest
    (ViSP's vpMatrix::pseudoInverse(svThreshold), vpServo's default 1e-6); rcond None: numpy's
    default (max(m, n) eps, which keeps values down to ~1e-15 and lets a near-singular J command
    an enormous twist)."""
    return np.linalg.pinv(J) if rcond is None else np.linalg.pinv(J, rcond=rcond)


def saturate_twist(v: np.ndarray, max_speed: float = 0.0, max_rate: float = 0.0) -> np.ndarray:
    """A camera twist v = [v; w] (camera frame, m/s and rad/s) scaled down as a whole so that no
    translation component exceeds max_speed (m/s) and no rotation component max_rate (rad/s): the
    factor is the smallest limit / |component| over the components past their limit, the direction
    is kept (vpRobot::saturateVelocities, as vpSimulatorCamera::setVelocity applies it, ViSP 3.5).
    A limit of 0 leaves its components free; both 0: v itself."""
    limits = np.array([max_speed] * 3 + [max_rate] * 3)
    over = (limits > 0) & (np.abs(v) > limits)
    if not over.any():
        return v
    return v * float(np.min(limits[over] / np.abs(v[over])))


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
                   inverse: str = "pinv", rcond: float | None = PINV_RCOND) -> np.ndarray:
    """u = -gain (L H)^+ e, the pseudo-inverse with vpServo's relative cut-off rcond (pinv);
    -gain (L H)^T e with inverse="transpose"; the damped inverse with inverse="damped"."""
    J = actuated(L, H)
    if inverse == "transpose":
        return -gain * J.T @ e
    if inverse == "damped":
        return -gain * damped_pinv(J) @ e
    if inverse != "pinv":
        raise ValueError(f"inverse: expected one of {INVERSES}, got {inverse!r}")
    return -gain * pinv(J, rcond) @ e


@dataclass(frozen=True)
class SmoothStart:
    """A smooth (continuous) start: the command starts from zero and joins the plain law after a
    few 1/mu (mu in 1/s). With v_task(t) = -lambda(e1(t)) e1(t):
    form "initial": v(t) = v_task(t) - exp(-mu t) v_task(0), the initial command at the initial gain;
    form "visp": v(t) = v_task(t) + lambda(e1(t)) e1(0) exp(-mu t), the initial error term at the
    current gain (vpServo::computeControlLaw(t), ViSP 3.5). The two agree for a constant gain."""

    mu: float
    form: str = "initial"

    def __post_init__(self):
        if self.form not in SMOOTH_START_FORMS:
            raise ValueError(f"form: expected one of {SMOOTH_START_FORMS}, got {self.form!r}")

    def __call__(self, v: np.ndarray, v0: np.ndarray, t: float, gain: float = 1.0, gain0: float = 1.0) -> np.ndarray:
        """v: the task command now, v0 its value at t = 0; gain, gain0: lambda now and at t = 0
        (used by form "visp": v0 gain / gain0 = -lambda(e1(t)) e1(0))."""
        scale = gain / gain0 if self.form == "visp" else 1.0
        return v - np.exp(-self.mu * t) * scale * v0
