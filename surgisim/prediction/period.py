"""The period of a physiological rhythm from the autocorrelation of the recent signal
(seed 003: the breathing period estimated online for repetitive control; the heart's fundamental
for the harmonic predictor).

Period: the normalised correlation r(L) of the signal's last W = segment max samples with the W
that came L before them (each channel's mean over those L + W removed, channels summed: the
newest data only, so that what came before the rhythm settled does not bias it), over lags L in
[min, max]; its interior local maxima above min_correlation are the candidates. A periodic
signal correlates as well at 2, 3, ... periods as at one, so picking the highest peak locks on
half or a third of the rate whenever the range admits it (a 1.6 Hz heart in a 0.65-2.5 Hz band
did). The period is the shortest candidate whose peak is within OCTAVE_TOLERANCE of the highest
(the harmonic-sieve rule of pitch detectors, e.g. YIN's first dip, de Cheveigne & Kawahara 2002),
refined by a parabola; None until a candidate shows (the caller falls back on a nominal period).
A peak at half that lag but below the tolerance is the waveform's second harmonic, not the
rate. segment 1 compares whole periods; a shorter one sees a change of rate sooner (the data of
the old rate leave a window of L + W), with more noise.

AutocorrelationTracker: a fundamental tracked that way (update(sample) at a fixed rate,
coast(), omega in rad/s, locked). It finds the rate anywhere in its band whatever it starts
from, where an adaptive oscillator (a WFLC, Riviere et al. 1998, which surgisim used before)
locks only near its start and can run away on a signal that starts still or ramps up. The
samples pass the band's prefilter (bands.Band: a low-pass for breathing, a high-pass for the
heart); a low-passed signal is kept
decimated to SAMPLES_PER_CUTOFF samples per period of its cutoff. Every every_s
the period is estimated over the band's admissible periods (1 / f_max .. 1 / f_min) from a
window of twice the longest; omega is the median of the last estimates found while they agree
(the lock's test below, the window's length aside: one outlier does not move it) and stays where
it was otherwise (the band's f0 at first): a harmonic bank run on a rate the estimates agree on,
not on the guesses of a tracker still searching. Its segment is the band's
(bands.Band.segment, in longest admissible periods, the same window W for every lag so that
their correlations compare): a short one sees a rate step sooner. Lock: the tracker locks once all but one of its last ACQUIRE_ESTIMATES
estimates found a period within LOCK_SPREAD (relative) of their median, and its window is full
(two of the longest periods: sooner, a signal that ramps in gave false locks on twice the
period); unlocked at the start, when no peak shows, and while the estimates disagree (a rate
still settling, an octave ambiguity the sieve did not resolve). Locked, it stays so while all
but one of its last KEEP_ESTIMATES (fewer) agree: a clean change of rate then moves the median
within two estimates without a loss of lock, while acquiring on more keeps out false locks on
the window's still start and ramp (docs/physiology.md). Units: the signal's own, seconds, rad/s.
"""
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from surgisim.prediction.bands import Band, butterworth, filter_step

MIN_CORRELATION = 0.3     # the tracker's peak threshold (the heart's harmonics lower the fundamental's peak)
OCTAVE_TOLERANCE = 0.6       # a shorter lag's peak at least this share of the highest is the period
SAMPLES_PER_CUTOFF = 10   # a low-passed signal is kept at this many samples per cutoff period
ACQUIRE_ESTIMATES = 5     # of the last estimates, all but one must find a period ...
LOCK_SPREAD = 0.04        # ... within this of their median for a lock; once locked,
KEEP_ESTIMATES = 3        # all but one of fewer keep it (and move the rate)


def estimate_period(x: np.ndarray, dt: float, min_s: float, max_s: float,
                    min_correlation: float = 0.6, segment: float = 1.0) -> float | None:
    """Period (s) of the rows of x (n, channels) sampled every dt, or None (see the module docstring)."""
    x = np.asarray(x, dtype=float)
    lo, hi = max(int(np.floor(min_s / dt)), 1), min(int(np.ceil(max_s / dt)), len(x) // 2 - 1)
    if hi - lo < 2:
        return None
    lags = np.arange(lo - 1, hi + 2)
    w = max(2, round(segment * hi))
    # For every lag at once: the last lag + w samples' mean (from the sums of the last k samples),
    # removed from the newest w (a) and from the w that came lag before them (b).
    means = (np.cumsum(x[::-1], axis=0)[lags + w - 1] / (lags + w)[:, None])[:, :, None]   # (lags, channels, 1)
    a = x[-w:].T - means
    b = sliding_window_view(x, w, axis=0)[len(x) - lags - w] - means                       # (lags, channels, w)
    denominator = np.sqrt(np.sum(a * a, axis=(1, 2)) * np.sum(b * b, axis=(1, 2)))
    r = np.divide(np.sum(a * b, axis=(1, 2)), denominator, out=np.zeros(len(lags)), where=denominator > 0)
    peaks = [i for i in range(1, len(r) - 1) if r[i] >= r[i - 1] and r[i] > r[i + 1] and r[i] >= min_correlation]
    if not peaks:
        return None
    best = max(r[k] for k in peaks)
    i = min(k for k in peaks if r[k] >= OCTAVE_TOLERANCE * best)
    curvature = r[i - 1] - 2 * r[i] + r[i + 1]
    offset = 0.5 * (r[i - 1] - r[i + 1]) / curvature if curvature < 0 else 0.0
    return float((lags[i] + offset) * dt)


class AutocorrelationTracker:
    """The fundamental of one band, tracked by estimate_period (see the module docstring)."""

    def __init__(self, band: Band, dt: float, every_s: float = 0.1):
        self.band = band
        self.omega = 2 * np.pi * band.f0_hz
        self._sos = butterworth(band.prefilter, band.prefilter_hz, dt, band.prefilter_order)
        self._state = np.zeros((len(self._sos), 2))
        self._keep = max(1, int(1.0 / (dt * SAMPLES_PER_CUTOFF * band.prefilter_hz))) if band.prefilter == "lowpass" else 1
        self.dt = dt * self._keep          # the window's sample spacing
        self._window = np.zeros(int(np.ceil(2.0 / band.f_min_hz / self.dt)) + 2)
        self._samples = self._kept = 0
        self._every = max(1, int(round(every_s / dt)))
        self._last = 0.0
        self._estimates: list = []         # the last ACQUIRE_ESTIMATES periods (None: no peak)
        self.locked = False

    def update(self, s: float) -> None:
        """Take one raw sample s."""
        self._push(filter_step(self._sos, self._state, s))

    def coast(self) -> None:
        """A time step without a sample: the last filtered value again (the window keeps its time base)."""
        self._push(self._last)

    def _push(self, value: float) -> None:
        self._last = value
        if self._samples % self._keep == 0:
            self._window[self._kept % len(self._window)] = value
            self._kept += 1
        self._samples += 1
        n = min(self._kept, len(self._window))
        if self._samples % self._every == 0 and n > 4:
            recent = np.roll(self._window, -(self._kept % len(self._window)))[-n:] \
                if self._kept >= len(self._window) else self._window[:n]
            period = estimate_period(recent[:, None], self.dt, 1.0 / self.band.f_max_hz, 1.0 / self.band.f_min_hz,
                                     MIN_CORRELATION, self.band.segment)
            self._estimates = (self._estimates + [period])[-ACQUIRE_ESTIMATES:]
            n = KEEP_ESTIMATES if self.locked else ACQUIRE_ESTIMATES
            found = [p for p in self._estimates[-n:] if p is not None]
            median = float(np.median(found)) if found else 0.0
            agree = sum(abs(p / median - 1) <= LOCK_SPREAD for p in found) >= n - 1
            self.locked = agree and self._kept >= len(self._window)
            if agree:
                self.omega = 2 * np.pi / median
