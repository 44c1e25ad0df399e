"""Drives of a higher order than drives.py's one lag: a discrete linear model per axis, its order
chosen by Rissanen's minimum description length (seed 003: a linearised robot model identified
by pseudo-random excitation; seed 004: velocity-controlled axes H(s), second order behind a PI
velocity loop, kinematics/axes.py; Ljung, "System Identification", 2nd ed., 1999, sections 4.2,
7.3 and 16.4).

Model per axis, at the control period T (s), from the encoder rate v_k = (q_k - q_{k-1}) / T and
the commands u_k issued at each control step:
  v_k + a_1 v_{k-1} + ... + a_n v_{k-n} = b_0 u_{k-d} + ... + b_n u_{k-d-n},
n the order, d >= 1 the delay (a compute delay of (d - 1) T, as in drives.py); n + 1 b's
because the mean rate over a period adds a zero to the sampled H(s). Estimated as an
output-error model: the ARX least-squares estimate (the equation above with an error term)
first, then the squared error of the rates simulated from the commands alone minimised from
there (scipy's least_squares): least squares reads the encoders' quantisation as equation error
and moves the poles toward zero, the output error does not. For n = 2..MAX_ORDER and d =
1..max_delay + 1 the model of least MDL = sum_i N ln V_i + p ln N wins (V_i axis i's mean
squared output error over its N rates, each axis in its own units, p the parameters of all
axes). The record must hold at least 120 periods (ten per parameter of the highest order, 7,
plus the longest delay, 5: breathing_laparoscope's 25 Hz loop needs controller.excitation_s =
5 s, where the one lag of drives.py needs 10 periods); the validation refits to two thirds of it.

What it gives: the poles (the roots of z^n + a_1 z^(n-1) + ... + a_n, continuous ln(z) / T,
1/s) and the lead a law needs from a command to the joints' response: the compute delay plus
the model's mean lag, (tau_g - 1) T with tau_g the DC group delay of B / A in periods,
  tau_g = sum_j (d + j) b_j / sum_j b_j - sum_i i a_i / (1 + sum_i a_i);
one lag tau behind the delay gives tau_g = d + tau / T, drives.py's lead. The fit and the
validation on the record's last third are drives.py's (positions simulated from the commands).
"""
from dataclasses import dataclass

import numpy as np

from surgisim.identification.drives import HELD_OUT, DriveModel, _position_fit

MAX_ORDER = 3


@dataclass(frozen=True)
class LinearModel:
    """The selected model: delay d (periods), a (axes, n), b (axes, n + 1), the control period (s)."""

    d: int
    a: np.ndarray
    b: np.ndarray
    period_s: float

    @property
    def order(self) -> int:
        return self.a.shape[1]

    def poles(self) -> np.ndarray:
        """(axes, n) continuous poles, 1/s (complex)."""
        return np.array([np.log(np.roots(np.concatenate(([1.0], a))).astype(complex)) / self.period_s
                         for a in self.a])

    def lead_s(self) -> np.ndarray:
        """Per axis, the compute delay plus the mean lag (module docstring), s."""
        tau_g = (self.b @ (self.d + np.arange(self.b.shape[1]))) / self.b.sum(axis=1) \
            - (self.a @ np.arange(1, self.order + 1)) / (1 + self.a.sum(axis=1))
        return (tau_g - 1) * self.period_s

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """v_hat (len(u) - 1, axes) from the commands u (len(u), axes) alone."""
        return np.column_stack([_simulate(u[:, i], self.a[i], self.b[i], self.d) for i in range(u.shape[1])])


def _simulate(u: np.ndarray, a: np.ndarray, b: np.ndarray, d: int) -> np.ndarray:
    """One axis: y_n = sum_j b_j u_{n-d-j} - sum_i a_i y_{n-i} for n = 1..len(u)-1 (v[n - 1])."""
    from scipy.signal import lfilter    # here, not at import: scipy is slow to import

    return lfilter(np.concatenate((np.zeros(d), b)), np.concatenate(([1.0], a)), u)[1:]


def _arx(v: np.ndarray, u: np.ndarray, n: int, d: int) -> np.ndarray:
    """One axis: theta = (a_1..a_n, b_0..b_n) by least squares on the equation error."""
    k = np.arange(max(n, d + n - 1), len(v))          # v[k] is period k + 1: u index k + 1 - d - j
    phi = np.column_stack([-v[k - i] for i in range(1, n + 1)] + [u[k + 1 - d - j] for j in range(n + 1)])
    return np.linalg.lstsq(phi, v[k], rcond=None)[0]


def _stable(a: np.ndarray, radius: float = 0.98) -> np.ndarray:
    """a with its roots pulled inside |z| <= radius (a start the simulation can run from)."""
    roots = np.roots(np.concatenate(([1.0], a)))
    roots = np.where(np.abs(roots) > radius, roots * radius / np.abs(roots), roots)
    return np.real(np.poly(roots))[1:]


def _output_error(v: np.ndarray, u: np.ndarray, n: int, d: int) -> tuple[np.ndarray, float]:
    """One axis: theta of least squared output error from the ARX start, and that error."""
    from scipy.optimize import least_squares

    theta = _arx(v, u, n, d)
    theta[:n] = _stable(theta[:n])

    def residual(th):
        r = v - _simulate(u, th[:n], th[n:], d)
        return np.where(np.isfinite(r), r, 1e6)

    solved = least_squares(residual, theta, method="lm", max_nfev=200 * (2 * n + 2))
    return solved.x, float(np.sum(residual(solved.x) ** 2))


def _fit_axes(v: np.ndarray, u: np.ndarray, n: int, d: int, period_s: float) -> tuple[LinearModel, list]:
    """Each axis's output-error model of order n and delay d; and their squared errors."""
    thetas, sse = zip(*(_output_error(v[:, i], u[:, i], n, d) for i in range(u.shape[1])))
    return LinearModel(d, np.array([t[:n] for t in thetas]), np.array([t[n:] for t in thetas]), period_s), list(sse)


def fit(commands: np.ndarray, encoders: np.ndarray, period_s: float, max_delay: int = 4) -> LinearModel | None:
    """The model of least MDL (module docstring) from the commands (n, axes) issued at each
    control step and the encoders (n, axes) read at the same steps; None when the record is too
    short for the highest order."""
    u, q = np.asarray(commands, dtype=float), np.asarray(encoders, dtype=float)
    v = np.diff(q, axis=0) / period_s
    if len(v) < 10 * (2 * MAX_ORDER + max_delay + 2):
        return None
    best, rates = None, len(v)
    for n in range(2, MAX_ORDER + 1):
        for d in range(1, max_delay + 2):
            model, sse = _fit_axes(v, u, n, d, period_s)
            mdl = sum(rates * np.log(max(e / rates, 1e-300)) for e in sse) + (2 * n + 1) * u.shape[1] * np.log(rates)
            if best is None or mdl < best[0]:
                best = (mdl, model)
    return best[1]


def scores(model: LinearModel, commands: np.ndarray, encoders: np.ndarray) -> tuple[float, float | None]:
    """(fit, validation) percent, the worst axis, as drives.py scores its model: the positions
    simulated from the commands; the validation refits the model's order and delay to the first
    two thirds and scores the last third."""
    u, q = np.asarray(commands, dtype=float), np.asarray(encoders, dtype=float)
    fitted = float(_position_fit(q, model.simulate(u), model.period_s).min())
    split = len(u) - int(len(u) * HELD_OUT)
    held, _ = _fit_axes(np.diff(q[:split], axis=0) / model.period_s, u[:split], model.order, model.d, model.period_s)
    return fitted, float(_position_fit(q[split - 1:], held.simulate(u)[split - 1:], model.period_s).min())


def identify(commands, encoders, period_s: float, axes: tuple) -> DriveModel | None:
    """The DriveModel of the model of least MDL on the given axes (the delay shared by them, the
    lead their median: the lag is the lead less the delay), scored as drives.py scores its own;
    None when the record is too short."""
    u, q = np.asarray(commands, dtype=float)[:, list(axes)], np.asarray(encoders, dtype=float)[:, list(axes)]
    model = fit(u, q, period_s)
    if model is None:
        return None
    fitted, validation = scores(model, u, q)
    delay = (model.d - 1) * period_s
    return DriveModel(delay, float(np.median(model.lead_s())) - delay, fitted, tuple(axes), validation, model.order)
