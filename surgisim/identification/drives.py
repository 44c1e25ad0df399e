"""The loop's delay and the drives' lag, identified from what the controller itself knows: the
commands it issued and the encoders it read at each control step (seed 004, "Manipulator
model": velocity-controlled axes, a first-order lag H(s) = 1 / (1 + tau s), behind the loop's
compute delay). A real holder's loop latency is measured so; a calibrated value is a belief.

Model per axis, at the control period T (s), from the encoder rate v_k = (q_k - q_{k-1}) / T, the
mean rate over period k: with the command held over each period (zero-order hold), the lag's
exact solution gives
    v_k = a v_{k-1} + b [(1 - c) u_{k-d} + (c - a) u_{k-d-1}],   a = exp(-T / tau),
    c = tau (1 - a) / T,
u the command issued at step k, b the drive's gain (1 when its encoders read its own units); c is
the share of a rate's gap the mean over a period still lacks, so a command shows partly in the
period it reaches the drive and partly in the next. A command issued at step n reaches the drive
after the compute delay; the period after that is the first whose encoders show it: the compute
delay is (d - 1) T. The lead a law needs, from its command to the joints' response, is the
compute delay plus tau.
Fitted by output error (v_hat simulated from the commands alone, so noise and quantisation in
the encoders do not bias a as they would in a least-squares ARX fit): for each d in
1..max_delay + 1 a golden-section search on a, b in closed form for each a; the d with the least
squared error over the excited axes. Each axis gets its own a; tau is their median. The fit
percentage is on the encoders' positions, the model's output simulated from the commands alone
(q_hat_k = q_0 + T sum v_hat), as system identification reports it (Ljung, "System
Identification", the NRMSE fit): 100 (1 - |q - q_hat| / |q - mean(q)|); on the rates, every
count of the encoders would read as misfit of an exact model. The model is fitted to the whole
record; its validation on fresh data is a second fit to the record's first two thirds, its
output simulated over the last third (from the commands, the positions from the encoders at the
split) and scored the same way on it (Ljung's cross-validation).
"""
from dataclasses import dataclass

import numpy as np

HELD_OUT = 1 / 3           # the record's last share, left out of the validation's fit
GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
SEARCH_STEPS = 40          # golden-section steps on a in [0, A_MAX]: |bracket| 0.618^40 ~ 4e-9
A_MAX = 0.999              # tau up to ~1000 control periods


@dataclass(frozen=True)
class DriveModel:
    """The identified loop: compute delay (s), the drives' time constant (s; of a higher-order
    model, linear.py, its mean lag), the fit (percent, on the encoders' positions, the worst
    excited axis), the axes it rests on, the fit on fresh data (the validation, percent, the worst
    axis; None when the record is too short to hold a third out), and the model's order."""

    delay_s: float
    time_constant_s: float
    fit_percent: float
    axes: tuple
    validation_percent: float | None = None
    order: int = 1


class DriveRecord:
    """A controller (parts.py) that passes another's commands through, recording each with the
    encoders it was given (a held command, None, as zeros)."""

    def __init__(self, controller):
        self.controller = controller
        self.commands: list = []
        self.encoders: list = []

    def command(self, t: float, measurement, encoders: np.ndarray):
        u = self.controller.command(t, measurement, encoders)
        self.encoders.append(np.array(encoders, dtype=float))
        self.commands.append(np.zeros(len(encoders)) if u is None else np.array(u, dtype=float))
        return u


def _lagged(u: np.ndarray, a: np.ndarray) -> np.ndarray:
    """s_k = a s_{k-1} + u_k from s = 0, per column (a per column)."""
    s = np.empty_like(u)
    acc = np.zeros(u.shape[1])
    for k, uk in enumerate(u):
        acc = a * acc + uk
        s[k] = acc
    return s


def _input(u_d: np.ndarray, u_d1: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(1 - c) u_{k-d} + (c - a) u_{k-d-1} per axis (column), c = tau (1 - a) / T = (a - 1) / ln a."""
    c = (a - 1) / np.log(np.maximum(a, 1e-300))     # the golden section never tries a = 0 itself
    return (1 - c) * u_d + (c - a) * u_d1


def _error(v: np.ndarray, u_d: np.ndarray, u_d1: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per axis (column), the squared error of the output-error model with its a and the best b;
    and that b."""
    s = _lagged(_input(u_d, u_d1, a), a)
    b = (v * s).sum(axis=0) / np.maximum((s * s).sum(axis=0), 1e-300)
    return ((v - b * s) ** 2).sum(axis=0), b


def _best_a(v: np.ndarray, u_d: np.ndarray, u_d1: np.ndarray) -> np.ndarray:
    """Per axis, the a in [0, A_MAX] of least error (golden section, all axes at once)."""
    lo, hi = np.zeros(v.shape[1]), np.full(v.shape[1], A_MAX)
    for _ in range(SEARCH_STEPS):
        x1, x2 = hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo)
        left = _error(v, u_d, u_d1, x1)[0] < _error(v, u_d, u_d1, x2)[0]
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
    return (lo + hi) / 2


def _fit(v: np.ndarray, u: np.ndarray, max_delay: int) -> tuple[int, np.ndarray, np.ndarray]:
    """(d, a, b) of least squared error over the rates v (n - 1, axes) from the commands u (n, axes)."""
    best = None
    for d in range(1, max_delay + 2):
        u_d, u_d1 = _delayed(u, d)
        a = _best_a(v, u_d[:len(v)], u_d1[:len(v)])
        errors, b = _error(v, u_d[:len(v)], u_d1[:len(v)], a)
        if best is None or errors.sum() < best[0]:
            best = (float(errors.sum()), d, a, b)
    return best[1:]


def _delayed(u: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """(u_{k-d}, u_{k-d-1}) for k = 1..n-1 (zeros before the record)."""
    u_d = np.vstack([np.zeros((d - 1, u.shape[1])), u[:len(u) - d]])
    return u_d, np.vstack([np.zeros((1, u.shape[1])), u_d[:-1]])


def _output(u: np.ndarray, d: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """v_hat (n - 1, axes): the model's rates simulated from the commands alone."""
    u_d, u_d1 = _delayed(u, d)
    return b * _lagged(_input(u_d, u_d1, a), a)


def _position_fit(q: np.ndarray, v_hat: np.ndarray, period_s: float) -> np.ndarray:
    """Per axis, the NRMSE fit (percent) of the positions q (m, axes) by q[0] + T sum(v_hat)."""
    q_hat = q[0] + period_s * np.vstack([np.zeros(q.shape[1]), np.cumsum(v_hat, axis=0)])
    spread = np.linalg.norm(q - q.mean(axis=0), axis=0)
    return 100 * (1 - np.linalg.norm(q - q_hat, axis=0) / np.maximum(spread, 1e-300))


def identify(commands, encoders, period_s: float, max_delay: int = 4, min_rate=1e-6) -> DriveModel | None:
    """The loop's DriveModel from the commands (n, joints) issued at each control step and the
    encoders (n, joints) read at the same steps, on the axes whose commands spread over more than
    min_rate (joint units/s; one number or one per joint); None when no axis was so commanded."""
    u, q = np.asarray(commands, dtype=float), np.asarray(encoders, dtype=float)
    axes = [j for j in range(u.shape[1]) if np.ptp(u[:, j]) > np.broadcast_to(min_rate, u.shape[1])[j]]
    if not axes or len(u) < max_delay + 3:
        return None
    u, q = u[:, axes], q[:, axes]
    v = np.diff(q, axis=0) / period_s              # v[k - 1] = v_k, k = 1..n-1
    d, a, b = _fit(v, u, max_delay)
    fit = _position_fit(q, _output(u, d, a, b), period_s)
    split = len(u) - int(len(u) * HELD_OUT)
    validation = None
    if len(u) - split >= 3 and split >= max_delay + 3:
        d_v, a_v, b_v = _fit(v[:split - 1], u, max_delay)
        validation = float(_position_fit(q[split - 1:], _output(u, d_v, a_v, b_v)[split - 1:], period_s).min())
    tau = float(np.median(-period_s / np.log(np.clip(a, 1e-12, A_MAX))))
    return DriveModel((d - 1) * period_s, tau, float(fit.min()), tuple(axes), validation)
