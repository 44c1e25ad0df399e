"""The flexible endoscope's image servo: open-loop identification of the motor-to-image Jacobian,
then the proportional law, optionally with repetitive control and backlash compensation (seed
003, "Breathing motion compensation with a flexible endoscope"; Ott et al.).

Inputs are what a real endoscope gives: the tracked patch's pixel (u, v) (or None when lost)
and the motor encoders latched at the frame's exposure (rad). Output: the two motors' position
setpoints (rad), once per control period T; the drives are position-servoed, so the law's motor
rates are integrated into the setpoint, q_c <- q_c + T q_dot.

Identification (the organ still): from the start q0, stages of settle_s each: hold (the tracker
takes its template), motor 1 + preload (beyond the backlash band, so that the next move is
transmitted whole), motor 1 + step, motor 1 back by the step plus half the calibrated backlash (a
reversal: the compensation's jump and the rest of the move cross the play, then the image
follows), then the same for motor 2; each move is a ramp over the
first half of its stage (a jump would leave the tracker's search window). At the end of each stage
the latest frame's (s, encoders) is recorded; column i of J_hat (px/rad) is the pixel change over
the encoder change of motor i's step, and motor i's backlash b_i the encoder travel of the
reversal that the image did not follow: b_i = J_i . ds / |J_i|^2 - dq_i (a reversal test; the
calibrated b only sizes the move). The compensation and the play operator use the identified b.

Servo: e = s* - s (px), q_dot = gain J_hat^-1 (e + u_rep) (rad/s), u_rep = 0 in "proportional"
mode and control/repetitive.py's output in "repetitive" mode, with the breathing period estimated
online from the disturbance the controller can infer, d = s - J_hat (p - p at the servo's
start), p the motor positions the cables are believed to transmit (the encoders through a play
operator of the identified backlash width: the inverse deadband's jumps are not bending), the
nominal period until it shows. A lost patch: the setpoint holds and the repetitive memory
records e = 0. With compensation on, the setpoint goes through control/backlash_inverse.py.
"""
from collections import deque
from dataclasses import dataclass

import numpy as np

from surgisim.control.backlash_inverse import BacklashInverse
from surgisim.control.repetitive import RepetitiveController
from surgisim.kinematics.transmission import Backlash
from surgisim.prediction.period import estimate_period

MIN_STEP_PX = 2.0       # an identification step must move the image at least this much
MAX_CONDITION = 50.0    # ... and the two columns must not be nearly parallel
STAGES = ("hold", "preload_1", "step_1", "back_1", "preload_2", "step_2", "back_2")
RAMP_FRACTION = 0.5          # each identification move ramps over this part of its stage (the tracker follows)
REVERSAL_TOLERANCE = 0.002   # rad of motor: the compensation's hysteresis (about 0.2 degrees of bending)
PERIOD_REFRESH = 5           # servo periods between period estimates (0.2 s at 25 Hz: a breath takes 3-5 s)


@dataclass(frozen=True)
class ServoParams:
    """mode "proportional" or "repetitive"; gain 1/s; desired_px (u, v); period_s T; repetitive
    gain k_r, Q taps, lead (control periods); the nominal and admissible breathing periods (s);
    backlash_rad the calibrated backlash b (rad of motor: the reversal's size), compensate whether the
    setpoints go through the inverse deadband; identification preload_rad, step_rad, settle_s."""

    mode: str
    gain: float
    desired_px: tuple
    period_s: float
    repetitive_gain: float
    q_taps: int
    lead: int
    nominal_period_s: float
    period_range_s: tuple
    backlash_rad: float
    compensate: bool
    preload_rad: float
    step_rad: float
    settle_s: float


class EndoscopeServo:
    def __init__(self, params: ServoParams, q0):
        self.p = params
        self.q_cmd = np.array(q0, dtype=float)
        self.compensation = (BacklashInverse(params.backlash_rad, REVERSAL_TOLERANCE, q0)
                             if params.compensate else None)
        self.play = Backlash(np.full(2, params.backlash_rad), q0)   # the believed transmitted motor positions
        self.uv: np.ndarray | None = None
        self.encoders = np.array(q0, dtype=float)
        self.samples: dict = {}                 # stage -> (uv, encoders) at its end
        self.J_hat: np.ndarray | None = None
        self.backlash_hat: np.ndarray | None = None   # identified per motor (rad)
        self.stage = STAGES[0]
        self._move: tuple | None = None          # (start s, setpoint before, move) of the stage's ramp
        max_period = int(np.ceil(params.period_range_s[1] / params.period_s))
        self.repetitive = RepetitiveController(params.repetitive_gain, params.q_taps, params.lead, max_period)
        self.disturbance: deque = deque(maxlen=2 * max_period)   # d (px) per servo period
        self.encoders_ref: np.ndarray | None = None
        self.period_estimate_s: float | None = None
        self._servo_steps = 0
        self.u_rep = np.zeros(2)
        self.failure = ""

    def measure(self, measurement) -> None:
        """A delivered frame's tracked pixel ("patch", None when lost) and the motor encoders
        latched with it (rad)."""
        uv = measurement.get("patch")
        self.uv = None if uv is None else np.asarray(uv, dtype=float)
        self.encoders = np.asarray(measurement.encoders, dtype=float)
        self.transmitted = self.play(self.encoders)

    def _identify(self, t: float) -> None:
        """Advance the identification schedule at time t (s since the start)."""
        index = min(int(t / self.p.settle_s + 1e-9), len(STAGES))
        if index == STAGES.index(self.stage) + 1:             # the current stage has just ended
            if self.uv is not None:
                self.samples[self.stage] = (self.uv, self.encoders)
            if index == len(STAGES):
                self._finish_identification()
                return
            self.stage = STAGES[index]
            motor = 0 if self.stage.endswith("1") else 1
            size = {"preload": self.p.preload_rad, "step": self.p.step_rad,
                    "back": -(self.p.step_rad + self.p.backlash_rad / 2.0)}[self.stage.partition("_")[0]]
            self._move = (index * self.p.settle_s, self.q_cmd.copy(), np.eye(2)[motor] * size)
        if self._move is not None:
            start, q, move = self._move
            self.q_cmd = q + move * min(1.0, (t - start) / (RAMP_FRACTION * self.p.settle_s))

    def _finish_identification(self) -> None:
        """J_hat from the two steps, the backlash from the two reversals; the stage "failed" (the
        motors hold) when the patch was lost during a move, a step or a reversal moved the image
        less than MIN_STEP_PX (the play swallowed it) or the columns are nearly parallel
        (condition number over MAX_CONDITION)."""
        columns, widths = [], []
        for motor in (1, 2):
            before, after, back = (self.samples.get(f"{stage}_{motor}") for stage in ("preload", "step", "back"))
            if before is None or after is None or back is None:
                self._fail(f"the patch was lost during motor {motor}'s move")
                return
            for move, (a, b) in (("step", (before, after)), ("reversal", (after, back))):
                if np.linalg.norm(b[0] - a[0]) < MIN_STEP_PX:
                    self._fail(f"motor {motor}'s {move} moved the image {np.linalg.norm(b[0] - a[0]):.2f} px "
                               f"(< {MIN_STEP_PX:g}): the backlash took it up")
                    return
            column = (after[0] - before[0]) / (after[1][motor - 1] - before[1][motor - 1])
            transmitted = column @ (back[0] - after[0]) / (column @ column)
            widths.append(max(0.0, transmitted - (back[1][motor - 1] - after[1][motor - 1])))
            columns.append(column)
        J = np.column_stack(columns)
        if np.linalg.cond(J) > MAX_CONDITION:
            self._fail(f"the two motors move the image along nearly one line (condition {np.linalg.cond(J):.0f})")
            return
        self.J_hat = J
        self.backlash_hat = np.array(widths)
        for operator in (self.play, self.compensation):
            if operator is not None:
                operator.width = self.backlash_hat
        self.stage = "servo"

    def _fail(self, why: str) -> None:
        self.stage, self.failure = "failed", f"identification: {why}"

    def _servo(self) -> None:
        p = self.p
        if self.encoders_ref is None:
            self.encoders_ref = self.transmitted.copy()
        if self.uv is None:
            e = np.zeros(2)
        else:
            e = np.asarray(p.desired_px) - self.uv
            self.disturbance.append(self.uv - self.J_hat @ (self.transmitted - self.encoders_ref))
        if p.mode == "repetitive":
            if self._servo_steps % PERIOD_REFRESH == 0:
                self.period_estimate_s = estimate_period(np.array(self.disturbance), p.period_s,
                                                         *p.period_range_s) if len(self.disturbance) > 2 else None
            self._servo_steps += 1
            period = self.period_estimate_s or p.nominal_period_s
            self.u_rep = self.repetitive.update(e, int(round(period / p.period_s)))
        if self.uv is not None:
            self.q_cmd = self.q_cmd + p.period_s * p.gain * np.linalg.solve(self.J_hat, e + self.u_rep)

    def command(self, t: float, measurement=None, encoders=None) -> np.ndarray:
        """Motor setpoints (rad) at time t (s since the start), from the latest measurement (given
        to measure(), with the encoders latched at its exposure)."""
        if self.stage == "servo":
            self._servo()
        elif self.stage != "failed":   # failed: hold where the identification left the motors
            self._identify(t)
        return self.compensation(self.q_cmd) if self.compensation is not None else self.q_cmd.copy()
