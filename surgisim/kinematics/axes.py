"""The manipulator's axes: decoupled, velocity-controlled, behind computed torque (seed 004,
"Manipulator model": computed torque makes each axis a double integrator, q_dot / tau* = 1 / s,
a velocity controller C_v closes the loop around it, H(s) is the result), with what a real
holder adds to the ideal: the computed torque's inertia model off the true inertia, and friction
the model does not cancel. Units: rad or m, seconds.

Per joint, with the velocity error e = u - v (u the commanded rate, v the joint's):
  a* = K_p (e + w / T_i),   w_dot = e          the PI velocity controller C_v (T_i = 0: P alone);
  a* within +-accel_limit                     (the torque limit over the modelled inertia);
  v_dot = r a* - beta v - gamma sign(v)       the axis: r = J_model / J = 1 / inertia_ratio,
                                              beta viscous friction / J (1/s), gamma Coulomb
                                              friction / J (units/s^2);
a joint at rest stays so while |r a*| <= gamma (static friction), and one whose rate would
cross zero stops there. Without the Coulomb term and the limit,
  H(s) = v / u = r K_p (s + 1 / T_i) / (s^2 + (r K_p + beta) s + r K_p / T_i)    (T_i > 0),
  H(s) = r K_p / (s + r K_p + beta)                                              (T_i = 0):
with r = 1, beta = 0 and T_i = 0 the first-order lag of joints.respond, tau = 1 / K_p.
Integrated with Heun's method on sub-steps of at most SERVO_DT (the servo's own period), the
command held over each call; the mean rate over a call (what the joint moves by) by the
trapezoid rule over the sub-steps.
"""
from dataclasses import dataclass

import numpy as np

SERVO_DT = 1e-4   # s: the velocity loop's sub-step (a 10 kHz servo)


@dataclass(frozen=True)
class AxisModel:
    """The axes' parameters (module docstring), the same for every joint but the limit."""

    gain: float                  # K_p, 1/s (1 / the scenario's time_constant_s)
    integral_time_s: float       # T_i, s (0: no integral action)
    inertia_ratio: float         # J / J_model
    viscous: float               # beta, 1/s
    coulomb: float               # gamma, units/s^2
    accel_limit: np.ndarray      # per joint, units/s^2 (inf: none)


class VelocityLoop:
    """Each joint's axis with its controller's integral state; respond() as joints.respond."""

    def __init__(self, model: AxisModel, n: int):
        self.model = model
        self.integral = np.zeros(n)

    def _derivatives(self, v: np.ndarray, w: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v_dot, w_dot, the drive's own acceleration r a*) at rate v, integral w, command u; at
        rest the friction opposes the drive (and holds the joint while the drive is under it:
        respond)."""
        m = self.model
        e = u - v
        a = m.gain * (e + (w / m.integral_time_s if m.integral_time_s > 0 else 0.0))
        drive = np.clip(a, -m.accel_limit, m.accel_limit) / m.inertia_ratio
        direction = np.where(v != 0, np.sign(v), np.sign(drive))
        return drive - m.viscous * v - m.coulomb * direction, (e if m.integral_time_s > 0 else np.zeros_like(e)), drive

    def respond(self, qdot: np.ndarray, qdot_cmd: np.ndarray, dt: float, commit: bool = True):
        """(the joints' rates at the step's end, their mean over it) after dt seconds of the
        command qdot_cmd from the rates qdot; the integral state kept unless commit is False (a
        look-ahead). With Coulomb friction a rate that would cross zero within a sub-step stops
        at zero, and a joint at rest stays so while its drive is under the friction (Karnopp's
        stick-slip model)."""
        n = max(1, int(np.ceil(dt / SERVO_DT - 1e-9)))
        h = dt / n
        v, w = np.array(qdot, dtype=float), self.integral.copy()
        total = 0.5 * v
        for k in range(n):
            dv1, dw1, drive = self._derivatives(v, w, qdot_cmd)
            dv2, dw2, _ = self._derivatives(v + h * dv1, w + h * dw1, qdot_cmd)
            v_next, w = v + 0.5 * h * (dv1 + dv2), w + 0.5 * h * (dw1 + dw2)
            if self.model.coulomb > 0:
                crossed = (v != 0) & ((np.sign(v + h * dv1) != np.sign(v)) | (np.sign(v_next) != np.sign(v)))
                stuck = (v == 0) & (np.abs(drive) <= self.model.coulomb)
                v_next = np.where(crossed | stuck, 0.0, v_next)
            v = v_next
            total += v if k < n - 1 else 0.5 * v
        if commit:
            self.integral = w
        return v, total / n
