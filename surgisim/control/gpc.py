"""Generalized predictive control of the compensator's inputs (Clarke, Mohtadi & Tuffs,
Automatica 1987; seed 003's physiological compensation: Gangloff & de Mathelin 2003, Ginhoux
2003, GPC on the robot's identified model, the periodic disturbance predicted and used as a
reference correction). Units: the inputs' own (m for the heart task's tip), seconds.

The model, per input axis, at the control period T: the identified loop (identification/):
a command issued at step k reaches the drive D periods later (the compute delay), and the
drive's rate r follows it as a first-order lag tau, the command held over each period:
  r_{n+1} = a r_n + (1 - a) u_{n-D},               a = exp(-T / tau),
  x_{n+1} = x_n + T [(1 - c) u_{n-D} + c r_n],     c = tau (1 - a) / T (the mean rate's share)
(tau = 0: a = c = 0). At step k, x_k from the encoders, r_k from the model run on the commands
issued (its internal state, as a Smith predictor's), the D commands in flight: the free response
f_j (j = 1..N) is x_{k+j} with no later command; G (N x Nu) the response to the inputs
u_{k+i}, i < Nu, each for one period, the last held to the horizon. w_j (j = 0..N) is the input
that cancels the disturbance predicted for step k + j (the compensator's reference correction)
and u_ref_i = (w_{i+D+1} - w_{i+D}) / T the rate at which the target moves while u_{k+i} acts;
u_ref_0 is instead w_{D+1}'s backward difference from one step's prediction to the next,
low-passed over the lag: the predictive law's feed-forward (control/compensation.py), which
follows the filter's corrections too. It is kept at every control step from the first
prediction on, whichever law commands (observe()), so that the law takes over from feedback's
on the target's rate of the moment, not on a difference across the hand-back.
The law minimises
  sum_{j = D+1}^{N} |f_j + G u - w_j|^2 + weight sum_{i < Nu} |u_i - u_ref_i|^2
(weight in s^2: metres against metres per second) and applies u_k, the first of
  u = u_ref + (G'G + weight I)^-1 G' (w - f - G u_ref),
that matrix's first row computed once. Clarke's GPC weighs the increments u_i - u_{i-1}
instead: against a target whose harmonics reach 7-10 Hz that weight slows the following of the
prediction as much as the feedback, where weighing the departure from the target's own rate
leaves the weight to the feedback alone, the structure of the compensator's reference
correction (docs/tasks/heart.md, "GPC").

The weight sets the closed loop's speed. matched_weight() chooses it for a comparison at the same
bandwidth as the compensator's other laws: the loop on its own model answers a step of w by 63%
at the lead (the delay and the lag) plus 1 / gain, as their feedback (time constant 1 / gain)
behind the same loop does; by bisection on log(weight).
"""
from collections import deque
from dataclasses import dataclass, replace
import math

import numpy as np


@dataclass(frozen=True)
class GpcParams:
    period_s: float        # T
    delay: int             # D, periods
    lag_s: float           # tau
    horizon: int           # N, periods from now (the delay's included): 1 <= Nu <= N - D
    control_horizon: int   # Nu
    weight: float          # s^2


def law(table, rate_hz: float, delay_s: float, lag_s: float, gain: float) -> GpcParams:
    """The law for a scenario's [gpc] table (sections.Gpc) on the loop identified (or believed)
    at the control rate: its horizons, and its weight matched to the feedback gain's bandwidth
    (matched_weight), where the table leaves them 0."""
    response_s = delay_s + lag_s + 1.0 / gain              # the feedback's step-response time
    delay = round(delay_s * rate_hz)
    ahead = max(1, round((table.horizon_s or 2 * response_s) * rate_hz))
    params = GpcParams(1.0 / rate_hz, delay, lag_s, delay + ahead, min(table.control_horizon or ahead, ahead), table.weight)
    return params if table.weight > 0 else replace(params, weight=matched_weight(params, response_s))


def _coefficients(p: GpcParams) -> tuple[float, float]:
    """(a, c) of the model (module docstring)."""
    if p.lag_s <= 0:
        return 0.0, 0.0
    a = float(np.exp(-p.period_s / p.lag_s))
    return a, p.lag_s * (1 - a) / p.period_s


def step(p: GpcParams, x: np.ndarray, r: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model over one period (module docstring): (x, r) from (x, r) with u reaching the drive."""
    a, c = _coefficients(p)
    return x + p.period_s * ((1 - c) * u + c * r), a * r + (1 - a) * u


def _run(p: GpcParams, x: np.ndarray, r: np.ndarray, arrivals) -> np.ndarray:
    """x over len(arrivals) periods (rows) from (x, r), the commands reaching the drive each period."""
    out = []
    for u in arrivals:
        x, r = step(p, x, r, u)
        out.append(x)
    return np.array(out)


def _gains(p: GpcParams) -> tuple[np.ndarray, np.ndarray]:
    """(G (N, Nu), the first row (N,) of (G'G + weight I)^-1 G'), rows j <= D zero."""
    S = np.concatenate(([0.0], _run(p, np.zeros(1), np.zeros(1), np.ones((p.horizon, 1)))[:, 0]))   # S_0..S_N
    pulse = np.diff(S, prepend=0.0)                  # P_m = S_m - S_{m-1}
    j, i = np.meshgrid(np.arange(1, p.horizon + 1), np.arange(p.control_horizon), indexing="ij")
    m = np.clip(j - i - p.delay, 0, p.horizon)
    G = np.where(i < p.control_horizon - 1, pulse[m], S[m]) * (j - i - p.delay >= 1)
    return G, np.linalg.solve(G.T @ G + p.weight * np.eye(p.control_horizon), G.T)[0]


class Gpc:
    """The law's state, per axis: the model's rate and the target's rate u_ref_0 (module
    docstring). The commands in flight are the caller's: the D issued before this one, oldest
    first, to command(); the one reaching the drive each period to issued()."""

    def __init__(self, params: GpcParams, n: int):
        p = params
        if not (p.delay >= 0 and 1 <= p.control_horizon <= p.horizon - p.delay):
            raise ValueError(f"GpcParams: expected 1 <= control_horizon <= horizon - delay, got {p.control_horizon}, "
                             f"{p.horizon} and {p.delay}")
        self.params = params
        self.G, self.K = _gains(params)
        self.rate = np.zeros(n)
        self.previous: np.ndarray | None = None      # w_{D+1} as last observed
        self.target_rate = np.zeros(n)               # u_ref_0

    def observe(self, w: np.ndarray) -> None:
        """The targets w (N + 1, n) of steps k..k+N at this control step, whichever law commands."""
        p = self.params
        if self.previous is None:
            self.target_rate = (w[p.delay + 1] - w[p.delay]) / p.period_s
        else:
            realised = (w[p.delay + 1] - self.previous) / p.period_s
            self.target_rate = self.target_rate + p.period_s / (p.period_s + p.lag_s) * (realised - self.target_rate)
        self.previous = w[p.delay + 1]

    def command(self, x: np.ndarray, w: np.ndarray, in_flight) -> np.ndarray:
        """The input rates (n,) at encoders x (n,) for the targets w (N + 1, n) this step observed,
        the D commands in flight (oldest first) still to reach the drive."""
        p = self.params
        zero = np.zeros_like(x)
        free = _run(p, x, self.rate, list(in_flight) + [zero] * (p.horizon - p.delay))
        u_ref = np.diff(w, axis=0)[p.delay:p.delay + p.control_horizon] / p.period_s
        u_ref[0] = self.target_rate
        return u_ref[0] + self.K @ (w[1:] - free - self.G @ u_ref)

    def issued(self, arriving: np.ndarray) -> None:
        """The command reaching the drive this period (issued D periods ago, whichever law gave
        it): the model's rate advances one period."""
        _, self.rate = step(self.params, np.zeros_like(self.rate), self.rate, arriving)


def step_response_time(p: GpcParams, steps: int = 400) -> float:
    """When (s) the loop of this law on its own model first reaches 63% of a unit step of w
    (within `steps` periods; inf if not)."""
    law, x, r = Gpc(p, 1), np.zeros(1), np.zeros(1)
    pending: deque = deque([np.zeros(1)] * p.delay)
    w = np.ones((p.horizon + 1, 1))
    for k in range(steps):
        law.observe(w)
        pending.append(law.command(x, w, pending))
        arriving = pending.popleft()
        law.issued(arriving)
        x, r = step(p, x, r, arriving)
        if x[0] >= 1 - np.exp(-1):
            return (k + 1) * p.period_s
    return np.inf


def matched_weight(p: GpcParams, time_s: float) -> float:
    """The weight (s^2) whose loop on the model reaches 63% of a step at time_s (module docstring),
    by bisection on its log over 1e-12..1e2; ValueError where no weight there does."""
    lo, hi = -12.0, 2.0
    steps = math.ceil(3 * time_s / p.period_s) + 1
    for _ in range(40):
        mid = (lo + hi) / 2
        if step_response_time(replace(p, weight=10**mid), steps) < time_s:
            lo = mid
        else:
            hi = mid
    if lo == -12.0 or hi == 2.0:
        raise ValueError(f"GPC: no weight in 1e-12..1e2 s^2 answers a step in {time_s:g} s on this loop")
    return 10 ** ((lo + hi) / 2)
