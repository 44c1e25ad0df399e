"""Prediction of a physiological disturbance by a Kalman filter over a bank of oscillators
(seed 003, "Physiological motions compensation": adaptive filtering of the harmonics of the heart
beat rate, prediction of the perturbation; Ginhoux 2003's periodic disturbance model).

Units: the disturbance d in metres, time in seconds, fundamentals omega_c in rad/s.

Model, per component c (breathing, heart) with fundamental omega_c tracked (period.py);
harmonic k = 1..K_c of it is a 2-state rotation (a, b) whose a is its share of d:
  [a; b]_{n+1} = Rot(k omega_c dt) [a; b]_n + w,   Rot(t) = [[cos t, -sin t], [sin t, cos t]],
  bias_{n+1}   = bias_n + w_bias,
  z_n          = sum_ck a_ck + bias + v.
The transition is rebuilt from the tracked fundamentals every sample, so the bank follows rate
drift. predict(h) rotates each harmonic by k omega_c h: d(t + h) = sum_ck a_ck(t + h) + bias.

Q and R come from OscillatorBank, in the signal's units: each harmonic's two states random-walk
at process_std_c (m/sqrt(s); Q block = process_std_c^2 dt I2, which commutes with the rotation),
the bias at bias_std (m/sqrt(s)); R = noise_std^2 (m^2), the measurement's white noise.
process_std lets amplitudes and phases drift and absorbs the per-cent errors of the tracked
fundamentals and the beat-to-beat variability of the motion. The bank models K harmonics; the
motion has more (world/motion.py), which it cannot predict: they are part of its error.

Which signal each tracker sees: bands are ordered from slow to fast; the first (breathing) tracks
the raw measurement through its low-pass; each later band tracks the measurement minus the
filter's prior estimate (before this sample's update) of the slower bands, so the heart tracker
sees the heartbeat without the breathing and without the delay of a filter sharp enough to
remove it. The bias is left to the tracker's high-pass (the bias state also soaks up slow
misfit). Until the breathing has locked the estimate is poor, so the heart locks after the
breathing.

The first agreed rate, in a bank of one band: it runs on its nominal rate omega (a guess) until
its tracker's estimates agree on omega'. Meanwhile the motion's harmonic j at j omega' was
followed by the state nearest to it, k = round(j omega' / omega) (the process noise turning its
phase); on omega', harmonic j belongs to state j. Where the two differ for some j <= K
(|omega' / omega - 1| > 1 / (2 j): a guess 30% off, as 0.27 Hz for a 0.45 Hz breath), what the
band learnt is in the wrong states, and the filter would drain it through the process noise over
seconds. Its states are then reopened to the prior (covariance initial_std^2, uncorrelated), all
of them: they are one fit, and beside reopened states the others' gain falls to nearly nothing.
For the same reason a bank of several bands is never reopened: reopening one band starves the
others, and the slower bands' estimate is what the faster bands' trackers see the motion
without (docs/physiology.md has the runs). Only at that first move: later changes of rate are
followed on states that hold the motion (a rate step moves the rate within two estimates,
period.py). `reopened` counts the reopenings (0 or 1).
"""
import functools
from dataclasses import dataclass

import numpy as np

from surgisim.prediction.bands import Band
from surgisim.prediction.period import AutocorrelationTracker


@dataclass(frozen=True)
class OscillatorBank:
    """Harmonics per component and the noise densities that set Q and R (module docstring);
    initial_std (m) is the prior std of every state."""

    harmonics: tuple[int, ...] = (3, 8)
    process_std: tuple[float, ...] = (5e-5, 3e-4)
    bias_std: float = 1e-4
    noise_std: float = 1e-4
    initial_std: float = 1e-2


@functools.lru_cache(maxsize=64)
def transition(omegas: tuple[float, ...], harmonics: tuple[int, ...], h: float) -> np.ndarray:
    """State transition over h seconds: block-diagonal Rot(k omega_c h) per harmonic, 1 for the bias.
    Remembered for the last arguments asked for (read-only): every sample asks for the sample
    period's, every command for the same horizon on each axis, whose predictors share their
    trackers and so their rates."""
    angles = np.concatenate([np.arange(1, n + 1) * w * h for w, n in zip(omegas, harmonics)])
    c, s = np.cos(angles), np.sin(angles)
    F = np.eye(2 * angles.size + 1)
    i = 2 * np.arange(angles.size)
    F[i, i], F[i, i + 1], F[i + 1, i], F[i + 1, i + 1] = c, -s, s, c
    F.flags.writeable = False
    return F


class HarmonicPredictor:
    """One axis: a fundamental tracker per band + the Kalman oscillator bank, one sample every dt seconds."""

    def __init__(self, bank: OscillatorBank, bands: tuple[Band, ...], dt: float, trackers: list | None = None,
                 update_trackers: bool = True):
        """trackers: one per band, each with update(sample), coast(), omega and locked
        (period.AutocorrelationTracker by default); another row's, shared, with update_trackers False (the same
        heart and breath seen on several axes: this row then runs its filter only)."""
        from filterpy.kalman import KalmanFilter   # here, not at import: filterpy imports scipy.stats (2 s)

        if not len(bank.harmonics) == len(bank.process_std) == len(bands):
            raise ValueError("OscillatorBank needs one harmonics count and one process_std per band")
        if any(a.f0_hz >= b.f0_hz for a, b in zip(bands, bands[1:])):
            raise ValueError("bands must be ordered from slow to fast")
        self.bank, self.dt = bank, dt
        self.trackers = trackers if trackers is not None else [AutocorrelationTracker(b, dt) for b in bands]
        self._update_trackers = update_trackers
        n = 2 * sum(bank.harmonics)
        self.kf = KalmanFilter(dim_x=n + 1, dim_z=1)
        self.kf.H = np.append(np.tile([1.0, 0.0], n // 2), 1.0)[None, :]
        q = np.concatenate([np.full(2 * k, s**2 * dt) for k, s in zip(bank.harmonics, bank.process_std)])
        self.kf.Q = np.diag(np.append(q, bank.bias_std**2 * dt))
        self.kf.R = np.array([[bank.noise_std**2]])
        self.kf.P = np.eye(n + 1) * bank.initial_std**2
        ends = np.cumsum((0,) + tuple(2 * k for k in bank.harmonics))
        self._component = np.zeros((len(bands), n + 1))
        for c, (lo, hi) in enumerate(zip(ends[:-1], ends[1:])):
            self._component[c, lo:hi:2] = 1.0
        self._nominal = self.trackers[0].omega
        self._on_nominal = len(bands) == 1            # a one-band bank, still on its nominal rate
        self.reopened = 0                             # (module docstring)

    @property
    def locked(self) -> bool:
        """The fastest band's tracker locked (period.py): its rate's errors dominate a short
        horizon's (at 8 ms, 20% off a 0.25 Hz breath moves its phase by 0.003 rad, off a 1.2 Hz
        beat's 6th harmonic by 0.07 rad); a band runs on its nominal rate until its tracker's
        estimates agree, then on the last agreed rate, the bank's process noise following its phase."""
        return self.trackers[-1].locked

    @property
    def omegas(self) -> np.ndarray:
        """Tracked fundamentals (rad/s), one per band."""
        return np.array([t.omega for t in self.trackers])

    def _transition(self, h: float) -> np.ndarray:
        """transition() at the tracked rates over h s."""
        return transition(tuple(t.omega for t in self.trackers), self.bank.harmonics, h)

    def _reopen_moved(self) -> None:
        """Reopen a one-band bank whose harmonics moved to other states when it left its nominal
        rate (module docstring)."""
        if not self._on_nominal or self.trackers[0].omega == self._nominal:
            return
        self._on_nominal = False
        j = np.arange(1, self.bank.harmonics[0] + 1)
        if (np.rint(j * self.trackers[0].omega / self._nominal) != j).any():
            n, P = 2 * self.bank.harmonics[0], self.kf.P
            P[:n, :] = 0.0
            P[:, :n] = 0.0
            P[:n, :n] = np.eye(n) * self.bank.initial_std**2
            self.reopened += 1

    def update(self, z: float) -> None:
        """Take the disturbance sample z (m) of the next time step."""
        self._reopen_moved()
        self.kf.F = self._transition(self.dt)
        self.kf.predict()
        x = self.kf.x[:, 0]
        if self._update_trackers:
            slower = np.concatenate(([0.0], np.cumsum(self._component @ x)[:-1]))
            for tracker, other in zip(self.trackers, slower):
                tracker.update(z - other)
        self.kf.update(z)

    def coast(self) -> None:
        """A time step without a sample (the measurement was lost): the filter's prediction only,
        the trackers' phases running on."""
        self._reopen_moved()
        self.kf.F = self._transition(self.dt)
        self.kf.predict()
        if self._update_trackers:
            for tracker in self.trackers:
                tracker.coast()

    def predict(self, horizon_s: float) -> float:
        """The disturbance (m) predicted horizon_s seconds after the last sample."""
        x = self._transition(horizon_s) @ self.kf.x[:, 0]
        return float(self.kf.H[0] @ x)

    def predict_series(self, first_s: float, step_s: float, n: int) -> np.ndarray:
        """predict(first_s + j step_s) for j = 0..n-1, up to rounding (one rotation a step)."""
        F = self._transition(step_s)
        x = self._transition(first_s) @ self.kf.x[:, 0]
        out = np.empty(n)
        for j in range(n):
            out[j] = self.kf.H[0] @ x
            x = F @ x
        return out


def scaled(bank: OscillatorBank, units_per_metre: float) -> OscillatorBank:
    """The bank for a disturbance in other units (pixels: about f / Z px per metre of motion)."""
    k = units_per_metre
    return OscillatorBank(bank.harmonics, tuple(s * k for s in bank.process_std), bank.bias_std * k,
                          bank.noise_std * k, bank.initial_std * k)
