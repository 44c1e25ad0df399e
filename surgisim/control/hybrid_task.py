"""Hybrid task: a primary visual task, and a secondary cost minimised in its null space
(Samson, Le Borgne & Espiau's task-function approach as Berry, Martinet & Gallice use it; seed
002, Sec. 3.1 eqs. (8)-(12) and Sec. 3.2 eq. (14)).

e1 is the primary task error (e1_dot = L v_c), v_c = [v; w] the camera twist in the camera frame,
and H the twist basis of the robot's inputs u (v_c = H u, as in control/law.py; the identity
when None). W = L H is the primary task's Jacobian in the inputs (full row rank, Ker(W) the
motions that leave e1 unchanged). g is the gradient of the secondary cost h_s with respect to the
inputs' integral (the position they drive) and g_dot its explicit time derivative dg/dt. With
W+ the Moore-Penrose inverse and P = I - W+ W the orthogonal projector onto Ker(W):
  e = W+ e1 + gamma P g                                    (eq. 8)
  u = -lambda e - gamma P dg/dt                            (eqs. 12 and 14)
so the secondary part of u lies in Ker(W): to first order it does not change e1. The projector is
orthogonal in the metric of u, so the inputs should be commensurate (e.g. rotation rates scaled
by a distance, to m/s): that choice is H's.
"""
import numpy as np

from surgisim.control.law import actuated


def null_space_projector(W: np.ndarray, W_pinv: np.ndarray | None = None) -> np.ndarray:
    """P = I - W+ W, the orthogonal projector onto Ker(W) (n x n for W m x n)."""
    W_pinv = np.linalg.pinv(W) if W_pinv is None else W_pinv
    return np.eye(W.shape[1]) - W_pinv @ W


def null_space_velocity(e1: np.ndarray, L: np.ndarray, g: np.ndarray, g_dot: np.ndarray, gain: float,
                        gamma: float, H: np.ndarray | None = None) -> np.ndarray:
    """Inputs u = -lambda (W+ e1 + gamma P g) - gamma P dg/dt (eqs. 8 and 14), P = I - W+ W;
    gain lambda in 1/s, gamma weighs the secondary task; u in H's units (v_c = H u)."""
    W = actuated(L, H)
    W_pinv = np.linalg.pinv(W)
    P = null_space_projector(W, W_pinv)
    return -gain * (W_pinv @ e1 + gamma * P @ g) - gamma * P @ g_dot


def velocity_tracking_cost(p: np.ndarray, p0: np.ndarray, velocity: np.ndarray,
                           t: float) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and its time derivative of Berry's navigation cost (Sec. 3.2)
    h_s = 1/2 |p - p0 - V t|^2: g = p - p0 - V t, dg/dt = -V, for the position p the inputs
    drive (m), its value p0 at t = 0 and the navigation velocity V (m/s)."""
    velocity = np.asarray(velocity, dtype=float)
    return np.asarray(p, dtype=float) - p0 - velocity * t, -velocity


class NavigationLaw:
    """Berry's hybrid law as a controller (parts.py): the primary task on the measurement's "box"
    (s = (x_c, y_c, L_L), normalized) towards s_star with the interaction matrix L at equilibrium,
    and from start_s on the navigation cost on the odometry (the encoders: the commanded
    translation integrated along the camera's x and y, m) at velocity (m/s), its clock advancing
    by period_s per command while the object is seen. Returns the camera twist H u; zero when the
    object is lost."""

    def __init__(self, gain: float, gamma: float, s_star: np.ndarray, L: np.ndarray, H: np.ndarray,
                 velocity: np.ndarray, start_s: float, period_s: float):
        self.gain, self.gamma, self.s_star, self.L, self.H = gain, gamma, s_star, L, H
        self.velocity, self.start_s, self.period_s = velocity, start_s, period_s
        self.odometry_at_start: np.ndarray | None = None
        self.navigation_time = 0.0       # s of travel with the object in view

    def command(self, t: float, measurement, encoders: np.ndarray) -> np.ndarray:
        s = measurement.get("box") if measurement is not None else None
        if s is None:
            return np.zeros(6)
        g, g_dot = np.zeros(5), np.zeros(5)
        if t >= self.start_s - 1e-9:
            if self.odometry_at_start is None:
                self.odometry_at_start = encoders
            g[:2], g_dot[:2] = velocity_tracking_cost(encoders, self.odometry_at_start, self.velocity,
                                                      self.navigation_time)
            self.navigation_time += self.period_s
        return self.H @ null_space_velocity(s - self.s_star, self.L, g, g_dot, self.gain, self.gamma, self.H)
