"""Rejection of a periodic physiological disturbance: feedback alone, or feedback plus the
predicted disturbance as a reference correction (seed 003, "Physiological motions
compensation": prediction of the perturbation, Ginhoux 2003; seed 004, the delays of a dynamic
visual loop).

Model, in feature space, around the working point where the Jacobian was estimated beforehand:
  y(t) = J (x(t) - x_ref) + d(t),
y the m measured features (pixels, metres), x the n = m inputs as the encoders read them (joint
positions), J (m x m, invertible) the estimate, d the disturbance: what the features would do had
the robot stayed at x_ref. d is *estimated from what the system measures*: each measurement at
exposure time t_k, with the encoders latched at that exposure, gives d_k = y_k - J (x_k - x_ref),
one sample per row to that row's predictor (rows can be measured at different times: the spot
and the depth on alternate frames).

  feedback    x_dot = gain J^-1 (y* - y_last): the classic law, blind to the loop's delay.
  predictive  the command acts at t + lead_s (compute delay and the drives' lag); the
              predictor gives d_hat at that time (horizon t + lead_s - t_k from the last sample);
              the input that cancels it is x_goal = x_ref + J^-1 (y* - d_hat), and
              x_dot = v_goal + gain (x_goal - x_ahead): the predicted disturbance as a reference
              correction, fed forward at the goal's own rate v_goal (the backward difference
              (x_goal - x_goal_prev) / period, the filter's corrections included, through a
              first-order low-pass of smoothing_s: the drives' lag, so that one sample's
              correction does not ask them for a step of rate), feedback on what is left.
              x_ahead = x plus the moves of the commands already issued but not yet acting (the
              controller's own output, a Smith predictor's internal model), so those are not
              asked for twice.
              Why the backward difference and not the model's rate (the derivative of d_hat at
              the filter's state): the filter's corrections move the goal too, and left to the
              feedback they make the tip trail the goal by their sum (heart_tracking, its
              measurements replayed: docs/tasks/heart.md, "Design notes").
  gpc         generalized predictive control on the identified loop (control/gpc.py): the
              inputs over a horizon chosen against the disturbance predicted at every step of
              it, x_goal's sequence the reference; the same predictors, the same hand-back.
Hand-back: in predictive (and gpc) mode the law is feedback's until the prediction has earned trust and
whenever it loses it (prediction/trust.py: its recent error at lead_s against the disturbance's
change over lead_s + 1 / gain, what feedback's residual is made of: at the start, after a change
of rate, on a rhythm the predictor does not model); unlocked_s counts that time (the name from
when a tracker's lock decided it; the metric time_unlocked_s keeps it). The predictors' trackers
do not decide it: a tracker still searching keeps its bank on its last agreed rate
(prediction/period.py). A predictor reopened at its first agreed rate restarts the trust's record,
over a period of that rate (prediction/trust.py).
A measurement lost for a few samples leaves its row's last one in place and its predictor coasts
over the gap on its model (one step per missed sample); a row unmeasured for longer than stale_s, or not measured yet, holds the robot
still until it is measured again.
"""
from collections import deque
from dataclasses import dataclass

import numpy as np

from surgisim.control.gpc import Gpc, GpcParams
from surgisim.linalg import damped_pinv
from surgisim.prediction.trust import PredictionTrust, memory_s

MODES = ("feedback", "predictive", "gpc")


@dataclass(frozen=True)
class CompensationParams:
    mode: str
    gain: float              # 1/s
    lead_s: float            # from the command to its effect on the joints, s
    y_star: np.ndarray       # goal features
    period_s: float          # control period, s
    pending: int             # commands issued but not acting yet (the compute delay, in periods)
    sample_s: float          # each row's sampling period (its measurements' spacing), s
    smoothing_s: float = 0.0  # the feed-forward rate's low-pass time constant, s (0: none)
    stale_s: float = 0.1     # a row not measured for longer is lost: hold still
    trust_memory_s: float = 1.0  # the prediction's errors averaged over this (one nominal period of the fastest rhythm), s
    gpc: GpcParams | None = None  # mode gpc's law


class Compensator:
    """predictors: one per feature row, each with update(sample) at its own fixed rate and
    predict(horizon_s) (prediction/harmonic.py, prediction/baselines.py)."""

    def __init__(self, params: CompensationParams, J: np.ndarray, x_ref: np.ndarray, predictors: list):
        if params.mode not in MODES:
            raise ValueError(f"mode: expected one of {MODES}, got {params.mode!r}")
        self.params = params
        self.J, self.J_inv = J, np.linalg.inv(J)
        self.x_ref = np.asarray(x_ref, dtype=float)
        self.predictors = predictors
        m = len(params.y_star)
        self.y_last = np.full(m, np.nan)
        self.t_last = np.full(m, np.nan)
        self.d_last = np.full(m, np.nan)
        self.d0 = np.full(m, np.nan)       # each row's first sample: the predictors see d - d0
        self.last_prediction: tuple | None = None   # (time predicted for, d_hat) at the last command
        self.d_rate = np.zeros(m)                    # d_hat's rate, low-passed (the feed-forward's)
        # the commands issued and not acting yet, oldest first (zeros before the first)
        self._issued: deque = deque([np.zeros(len(x_ref))] * params.pending, maxlen=params.pending) if params.pending else None
        self.unlocked_s = 0.0                        # predictive or gpc commands given by feedback's law
        if params.mode == "gpc" and (params.gpc is None or params.gpc.delay != params.pending
                                     or not all(hasattr(q, "predict_series") for q in predictors)):
            raise ValueError("mode gpc: expected its GpcParams, their delay the commands pending, and harmonic "
                             "predictors (predict_series)")
        self.gpc = Gpc(params.gpc, m) if params.mode == "gpc" else None
        self._reopened = [getattr(q, "reopened", 0) for q in predictors]   # each row's reopenings, as last seen
        self.trust = PredictionTrust(m, params.lead_s, params.lead_s + 1.0 / params.gain, params.sample_s,
                                     params.trust_memory_s)

    def measure(self, t: float, x: np.ndarray, y: np.ndarray, rows) -> None:
        """Features y[rows] measured at exposure time t (s) with the encoders x at that exposure."""
        p = self.params
        rows = list(rows)
        d = (np.asarray(y, dtype=float) - self.J @ (x - self.x_ref))[rows]
        first = np.isnan(self.d0[rows])
        self.d0[np.array(rows)[first]] = d[first]
        for i, di in zip(rows, d):
            if not np.isnan(self.t_last[i]):   # samples lost since the last: the model runs on alone
                for _ in range(round((t - self.t_last[i]) / p.sample_s) - 1):
                    self.predictors[i].coast()
            sample = float(di - self.d0[i])
            self.predictors[i].update(sample)
            reopened = getattr(self.predictors[i], "reopened", 0)   # harmonic.py's count (0 or 1)
            if reopened != self._reopened[i]:
                self._reopened[i] = reopened
                self.trust.restart(memory_s(*self.predictors[i].omegas / (2 * np.pi)))
            self.trust.sample(i, t, sample, self.predictors[i].predict(self.trust.lead_s))
        self.y_last[rows], self.t_last[rows], self.d_last[rows] = np.asarray(y, dtype=float)[rows], t, d

    def predicted(self, t: float) -> np.ndarray:
        """d_hat(t) from each row's predictor, t after its last sample."""
        return self.d0 + np.array([p.predict(hi) for p, hi in zip(self.predictors, t - self.t_last)])

    def predicted_series(self, t: float, step_s: float, n: int) -> np.ndarray:
        """(n, rows): d_hat(t + j step_s), j = 0..n-1 (a harmonic predictor's predict_series)."""
        return self.d0 + np.column_stack([p.predict_series(h, step_s, n) for p, h in zip(self.predictors, t - self.t_last)])

    def command(self, t: float, x: np.ndarray) -> np.ndarray:
        """Input rates now (time t, encoders x); zeros (hold still) until every row has been
        measured and while one's last measurement is older than stale_s. Once every row has been
        measured, the prediction at the command's effect is kept in last_prediction (whatever
        the mode: for the recording and the metrics)."""
        p = self.params
        if not np.isnan(self.t_last).any():
            d = self.predicted(t + p.lead_s)
            if self.last_prediction is not None:
                rate = (d - self.last_prediction[1]) / p.period_s
                self.d_rate += p.period_s / (p.period_s + p.smoothing_s) * (rate - self.d_rate)
            self.last_prediction = (t + p.lead_s, d)
            if self.gpc is not None:    # its targets over the horizon, kept whichever law commands
                w = self.x_ref + (p.y_star - self.predicted_series(t, p.period_s, p.gpc.horizon + 1)) @ self.J_inv.T
                self.gpc.observe(w)
        feedback = p.mode == "feedback" or not self.trust.trusted
        if np.isnan(self.t_last).any() or (t - self.t_last).max() > p.stale_s:
            x_dot = np.zeros(len(x))
        elif feedback:
            self.unlocked_s += p.period_s if p.mode != "feedback" else 0.0
            x_dot = p.gain * self.J_inv @ (p.y_star - self.y_last)
        elif self.gpc is not None:
            x_dot = self.gpc.command(x, w, self._issued or ())
        else:
            x_goal = self.x_ref + self.J_inv @ (p.y_star - d)
            x_ahead = x + p.period_s * sum(self._issued) if self._issued else x
            x_dot = -self.J_inv @ self.d_rate + p.gain * (x_goal - x_ahead)
        arriving = self._issued[0] if self._issued else x_dot
        if self._issued is not None:   # every command issued, zeros included
            self._issued.append(x_dot)
        if self.gpc is not None:
            self.gpc.issued(arriving)
        return x_dot


class TipCompensation:
    """The compensator as a controller (parts.py) of a fulcrum holder's tip: its tip velocity
    (world, m/s; x the tip's position from the encoders through the holder's model) to the rates
    of the driven joints through the tip's position Jacobian (damped near singularities), the
    other joints held. Measurements reach the compensator through its own measure()."""

    def __init__(self, compensator: Compensator, holder, driven: list):
        self.compensator = compensator
        self.holder = holder
        self.driven = driven

    def command(self, t: float, measurement, encoders: np.ndarray) -> np.ndarray:
        x_dot = self.compensator.command(t, self.holder.tool_pose(encoders)[:3, 3])
        q_dot = np.zeros(len(encoders))
        q_dot[self.driven] = damped_pinv(self.holder.position_jacobian(encoders)[:, self.driven]) @ x_dot
        return q_dot


class JointCompensation:
    """The compensator as a controller (parts.py) on some of a holder's joints: x those joints'
    encoders (latched with each frame for the measurement, now for the command), y the feature
    `feature` of each measurement (pixels; a lost one is not measured), the compensator's rates
    on those joints, the others held."""

    def __init__(self, compensator: Compensator, inputs: tuple, feature: str):
        self.compensator = compensator
        self.inputs = list(inputs)
        self.feature = feature

    def measure(self, measurement) -> None:
        y = measurement.get(self.feature)
        if y is not None:
            self.compensator.measure(measurement.t, measurement.encoders[self.inputs], y, (0, 1))

    def command(self, t: float, measurement, encoders: np.ndarray) -> np.ndarray:
        q_dot = np.zeros(len(encoders))
        q_dot[self.inputs] = self.compensator.command(t, encoders[self.inputs])
        return q_dot
