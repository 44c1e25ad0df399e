"""Physiological organ motion: breathing and heartbeat, and replay of a recorded profile.

Frames and units. r is the organ's rest pose (end of exhale, heart at end-diastole), o the
moving organ; both have the axes of the phantom frame (phantoms/make_phantom.py): x
left-right along the liver's long axis, y cranio-caudal, z anterior (up, toward the scope).
displacement(t) is rMo(t), so the organ's pose is wMo(t) = wMr rMo(t). A rest point x moves to
R (x - c) + c + p: p is the translation of the centre c, R a small rotation about it. Metres,
seconds, radians; rates in Hz; phases in radians, unwrapped (2 pi per cycle).

Sources. Seed 003, "Physiological motions compensation" (Ginhoux 2003): a slow motion (about
0.25 Hz, breathing) and a fast one (about 1.5 Hz, heartbeat) with many harmonics (12 filtered);
DESIGN.md "Reference facts" and "Reference facts for results that carry": breathing 0.2-0.33 Hz,
liver 8-14 mm peak to peak, mechanical ventilation very regular, spontaneous breathing varying
in depth and period; heartbeat 1-1.7 Hz at rest (anaesthetised pigs 1.3-2 Hz), about 10 mm peak
to peak per axis, RR intervals varying by a few per cent (less under anaesthesia), respiratory
sinus arrhythmia, the diastole shortening much more than the systole as the rate rises.

- Rhythms, cycle by cycle. Each motion is a schedule of cycles (breaths, beats) with start
  times T_k. The mean rate f(t) = f0 (1 + delta(t)) (1 + s H(t - t_s)): delta(t) = drift sum_j
  c_j sin(2 pi nu_j t + beta_j) with sum c_j = 1 (so |delta| <= drift), nu_j ~ U(0.5, 1.5) /
  drift_period_s, s a rate step at t_s; its phase theta(t) = theta0 + 2 pi int_0^t f in closed
  form. Cycle k lasts P_k (1 + n_k + m(T_k)), P_k the time theta takes to advance 2 pi from T_k:
  n_k the cycle-to-cycle variability, an AR(1) sequence (coefficient MEMORY) of standard
  deviation cycle_variability (clipped to 3 of them); m(t) a modulation (the heart's
  respiratory sinus arrhythmia, below; 0 for breathing). With no variability the cycles start
  where theta is 0 mod 2 pi. The schedule covers horizon_s; later times repeat it.
- Breathing: Lujan et al. 1999 (Med. Phys. 26(5), "A method for incorporating organ motion due
  to breathing into 3D dose calculations"): z(t) = z0 - b cos^2n(pi t / T - phi), z0 the
  exhale position. Here the displacement is b_k sin^2n(pi w) along the inhale direction d, which
  is Lujan's with phi = pi/2 (the cycle starts at end of exhale) when w is the breath's cycle
  fraction u. To make inhale faster than exhale, w is u warped piecewise linearly: u in [0, f]
  maps to w in [0, 1/2] (inhale, peak at w = 1/2) and [f, 1] to [1/2, 1] (exhale), f =
  inhale_fraction (1/3 by default: the usual 1:2 inspiratory to expiratory time ratio; 1/2
  gives Lujan's symmetric curve). The curve stays C1 (sin^2n and its slope vanish at w = 0 and
  1/2 is its peak). A rotation of angle rotation * (b_k / b) sin^2n(pi w) about a fixed axis
  goes in phase. b_k, the depth of breath k, is b (1 + sigma e_k), e_k standard normal clipped
  to +-2.5, changing at end of exhale where the curve is 0 (so the motion stays continuous).
- Heartbeat: a wall-motion waveform in the beat's own time tau (s since the beat started), not
  a Fourier series: per axis a, knots at end-diastole 0, end-systole A_a, end of rapid filling
  alpha_a A_a, end of diastasis beta_a A_a, and end-diastole 0 again after the atrial kick,
  joined by raised cosines (C1, so the spectrum has every harmonic, falling off as k^-3).
  Systole lasts systole_s sqrt(RR), rapid filling half that, the atrial kick a third (Bazett's
  square root; RR the beat's duration in s), the diastasis the rest: at 60 bpm systole 0.30 s
  of 1 s, at 120 bpm 0.21 s of 0.5 s. A_a = +-peak_to_peak_a, alpha_a ~ U(0.2, 0.45), beta_a =
  alpha_a U(0.5, 0.8), drawn from the seed; beat k's amplitude is A (1 + sigma e_k), e_k
  standard normal clipped to +-2.5 (every beat starts and ends at rest: continuous).
  Respiratory sinus arrhythmia: m(T) = -rsa (2 g(T) - 1), g the nominal breathing curve
  sin^2n(pi w) in [0, 1]: beats shorten toward peak inhale. Arrhythmia, beat by beat: an early
  beat plays its waveform in (1 - prematurity) of its slot and holds at rest for the rest (a
  premature beat and its compensatory pause: the rhythm goes on in step); a skipped beat holds
  at rest.
- Replay: a CSV profile t, x, y, z [, rx, ry, rz] (m; rotation vector, rad) interpolated
  linearly and looped with period t_last - t_first (the last row is where the loop restarts:
  equal to the first for a seamless loop). Replayed motion adds to the synthetic parts.

Defaults describe a ventilated, anaesthetised patient (DESIGN.md): a ventilator's breaths with
1% period and 5% depth variability, a heart with 1.5% beat-to-beat RR variability, 1% sinus
arrhythmia, 3% beat-to-beat amplitude and a 2% slow rate drift. Spontaneous breathing varies
far more (docs/physiology.md gives values).
"""
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from surgisim.errors import ScenarioError

MAX_CYCLES = 16384     # per-cycle draws: the same sequence whatever the horizon
MEMORY = 0.5           # AR(1) coefficient of the cycle-to-cycle variability
CLIP = 2.5             # amplitude draws clipped to +-CLIP standard deviations
DRIFT_TERMS = 3
FILLING, ATRIAL = 0.5, 1 / 3   # rapid filling and atrial kick, in systoles
NORMAL, EARLY, SKIPPED = 0, 1, 2
COLUMNS = ("t", "x", "y", "z", "rx", "ry", "rz")


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


def _unit(v, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    _check(v.shape == (3,) and np.linalg.norm(v) > 0, f"{name}: expected a non-zero 3-vector, got {v.tolist()}")
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Rhythm:
    """A mean rate: nominal rate_hz, a slow drift bounded by +-drift (relative), a relative step
    (e.g. 0.1: +10%) from step_time_s on; and the cycle-to-cycle standard deviation of the
    period, relative (cycle_variability)."""

    rate_hz: float
    drift: float = 0.02
    drift_period_s: float = 30.0
    step: float = 0.0
    step_time_s: float = math.inf
    cycle_variability: float = 0.0

    def __post_init__(self):
        _check(self.rate_hz > 0, f"rate_hz: expected > 0, got {self.rate_hz}")
        _check(0 <= self.drift < 0.5, f"drift: expected in [0, 0.5), got {self.drift}")
        _check(self.drift_period_s > 0, f"drift_period_s: expected > 0, got {self.drift_period_s}")
        _check(-0.5 < self.step < 1.0, f"step: expected in (-0.5, 1), got {self.step}")
        _check(0 <= self.cycle_variability <= 0.3,
               f"cycle_variability: expected in [0, 0.3], got {self.cycle_variability}")


@dataclass(frozen=True)
class Breathing:
    """Lujan's breathing: peak_to_peak (m) along direction (inhale), rotation (rad, at peak
    inhale) about axis, breath-to-breath relative depth std amplitude_variability."""

    rhythm: Rhythm = Rhythm(0.25, cycle_variability=0.01)
    peak_to_peak: float = 0.010
    n: int = 2
    inhale_fraction: float = 1 / 3
    direction: tuple = (0.1, 1.0, 0.3)
    rotation: float = math.radians(2.0)
    axis: tuple = (1.0, 0.0, 0.0)
    amplitude_variability: float = 0.05

    def __post_init__(self):
        _check(self.peak_to_peak >= 0, f"peak_to_peak: expected >= 0, got {self.peak_to_peak}")
        _check(isinstance(self.n, int) and self.n >= 1, f"n: expected an integer >= 1, got {self.n}")
        _check(0 < self.inhale_fraction < 1, f"inhale_fraction: expected in (0, 1), got {self.inhale_fraction}")
        _check(0 <= self.amplitude_variability < 0.4,
               f"amplitude_variability: expected in [0, 0.4), got {self.amplitude_variability}")
        _unit(self.direction, "direction")
        _unit(self.axis, "axis")


@dataclass(frozen=True)
class Heartbeat:
    """Heart wall motion: peak_to_peak (m) per axis of r; systole_s the systole at RR = 1 s;
    beat-to-beat relative amplitude std amplitude_variability; respiratory sinus arrhythmia rsa
    (relative RR modulation); each beat early with probability early_probability, skipped with
    skip_probability."""

    rhythm: Rhythm = Rhythm(1.2, cycle_variability=0.015)
    peak_to_peak: tuple = (0.005, 0.005, 0.010)
    systole_s: float = 0.30
    amplitude_variability: float = 0.03
    rsa: float = 0.01
    early_probability: float = 0.0
    skip_probability: float = 0.0
    prematurity: float = 0.3

    def __post_init__(self):
        ptp = np.asarray(self.peak_to_peak, dtype=float)
        _check(ptp.shape == (3,) and np.all(ptp >= 0), f"peak_to_peak: expected 3 values >= 0, got {ptp.tolist()}")
        _check(0.1 <= self.systole_s <= 0.5, f"systole_s: expected in [0.1, 0.5], got {self.systole_s}")
        _check(0 <= self.amplitude_variability < 0.4,
               f"amplitude_variability: expected in [0, 0.4), got {self.amplitude_variability}")
        _check(0 <= self.rsa <= 0.2, f"rsa: expected in [0, 0.2], got {self.rsa}")
        p, q = self.early_probability, self.skip_probability
        _check(p >= 0 and q >= 0 and p + q <= 1,
               f"early_probability, skip_probability: expected >= 0 with a sum <= 1, got {p}, {q}")
        _check(0 <= self.prematurity < 1, f"prematurity: expected in [0, 1), got {self.prematurity}")


@dataclass(frozen=True)
class MotionConfig:
    """Which motions act (None: absent), the rotation centre (m, in r), the seed and the
    schedule's horizon (s)."""

    breathing: Breathing | None = Breathing()
    heartbeat: Heartbeat | None = None
    profile: Path | None = None
    centre: tuple = (0.0, 0.0, 0.0)
    seed: int = 0
    horizon_s: float = 600.0

    def __post_init__(self):
        _check(np.shape(self.centre) == (3,), f"centre: expected 3 values (m), got {self.centre}")
        _check(self.horizon_s > 0, f"horizon_s: expected > 0, got {self.horizon_s}")


@dataclass(frozen=True, eq=False)
class Clock:
    """A rhythm with its drift and initial phase drawn, and its cycles scheduled."""

    rhythm: Rhythm
    phase0: float
    drift_c: np.ndarray       # (DRIFT_TERMS,) weights, drift * c_j
    drift_nu_hz: np.ndarray   # (DRIFT_TERMS,)
    drift_beta: np.ndarray    # (DRIFT_TERMS,)
    starts: np.ndarray | None = None   # (n + 1,) cycle start times T_k, s, the first <= 0


@dataclass(frozen=True, eq=False)
class Profile:
    """A replayed profile: times (n,) s, translations (n, 3) m, rotation vectors (n, 3) rad."""

    source: str
    t: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True, eq=False)
class Motion:
    """A drawn motion: evaluate it with displacement(), parts() and rhythms()."""

    config: MotionConfig
    centre: np.ndarray
    breathing: Clock | None = None
    gains: np.ndarray | None = None         # (MAX_CYCLES,) b_k / b
    direction: np.ndarray | None = None
    axis: np.ndarray | None = None
    heart: Clock | None = None
    heart_amplitude: np.ndarray | None = None   # (3,) A_a, m
    heart_knots: np.ndarray | None = None       # (3, 6) knot values of each axis, in A_a (the last: at rest)
    heart_gains: np.ndarray | None = None       # (MAX_CYCLES,)
    segment_start: np.ndarray | None = None     # (beats, 5) s into each beat (_segments)
    segment_length: np.ndarray | None = None    # (beats, 5) s
    profile: Profile | None = None


@dataclass(frozen=True, eq=False)
class Parts:
    """Ground truth at t: translation = breathing + heart + replay (..., 3) m; rotation (..., 3, 3)."""

    translation: np.ndarray
    rotation: np.ndarray
    breathing: np.ndarray
    heart: np.ndarray
    replay: np.ndarray


@dataclass(frozen=True, eq=False)
class Rhythms:
    """Mean rates f(t) (Hz, without the cycle-to-cycle variability) and unwrapped cycle phases
    (rad, 2 pi (k + u) in cycle k at fraction u: 0 mod 2 pi at end of exhale / end-diastole) of
    the rhythms; None for an absent motion."""

    breathing_hz: np.ndarray | None
    heart_hz: np.ndarray | None
    breathing_phase: np.ndarray | None
    heart_phase: np.ndarray | None


def _draw_clock(rhythm: Rhythm, rng: np.random.Generator) -> Clock:
    c = rng.uniform(0.5, 1.0, DRIFT_TERMS)
    return Clock(rhythm, float(rng.uniform(0, 2 * np.pi)), rhythm.drift * c / c.sum(),
                 rng.uniform(0.5, 1.5, DRIFT_TERMS) / rhythm.drift_period_s, rng.uniform(0, 2 * np.pi, DRIFT_TERMS))


def _variability(rng: np.random.Generator, std: float) -> np.ndarray:
    """n_k (MAX_CYCLES,): AR(1) with coefficient MEMORY and standard deviation std, clipped to 3 std."""
    e = np.sqrt(1 - MEMORY ** 2) * rng.standard_normal(MAX_CYCLES)
    n = np.empty(MAX_CYCLES)
    n[0] = e[0] / np.sqrt(1 - MEMORY ** 2)
    for k in range(1, MAX_CYCLES):
        n[k] = MEMORY * n[k - 1] + e[k]
    return std * np.clip(n, -3.0, 3.0)


def _gains(rng: np.random.Generator, std: float) -> np.ndarray:
    return 1.0 + std * np.clip(rng.standard_normal(MAX_CYCLES), -CLIP, CLIP)


def _schedule(c: Clock, jitter: np.ndarray, horizon_s: float, modulation=None) -> np.ndarray:
    """Cycle start times T_k covering [0, horizon_s] (module docstring): T_{k+1} = T_k + P_k (1 +
    n_k + m(T_k)), P_k from the mean phase, inverted on a grid (linear interpolation)."""
    slowest = c.rhythm.rate_hz * (1 - c.rhythm.drift) * min(1.0, 1 + c.rhythm.step)
    grid = np.arange(-2.0 / slowest, horizon_s + 4.0 / slowest, 0.002)
    theta = _phase(c, grid)
    starts = [float(np.interp(0.0, theta, grid))]      # theta(0) = theta0 in [0, 2 pi): T_0 <= 0
    k = 0
    while starts[-1] <= horizon_s and k < MAX_CYCLES - 1:
        t = starts[-1]
        period = float(np.interp(np.interp(t, grid, theta) + 2 * np.pi, theta, grid)) - t
        extra = modulation(t) if modulation is not None else 0.0
        starts.append(t + period * (1.0 + jitter[k] + extra))
        k += 1
    return np.array(starts)


def _cycles(c: Clock, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cycle index k, time into it tau (s) and its duration (s) at times t."""
    s = c.starts
    t = s[0] + np.mod(t - s[0], s[-1] - s[0])
    k = np.minimum(np.maximum(np.searchsorted(s, t, side="right") - 1, 0), len(s) - 2)
    return k, t - s[k], s[k + 1] - s[k]


def _segments(starts: np.ndarray, beats: np.ndarray, h: Heartbeat) -> tuple[np.ndarray, np.ndarray]:
    """Each scheduled beat's waveform segments (module docstring): their start times (s into the
    beat) and lengths (s), (beats, 5): systole, rapid filling, diastasis, atrial kick, then rest
    (infinite). An early beat plays in (1 - prematurity) of its slot; a skipped one rests."""
    rr = np.diff(starts)
    kind = beats[:len(rr)]
    played = np.where(kind == EARLY, (1 - h.prematurity) * rr, np.where(kind == SKIPPED, 0.0, rr))
    systole = h.systole_s * np.sqrt(played)
    phases = np.stack([systole, FILLING * systole, np.zeros_like(rr), ATRIAL * systole], axis=1)
    phases *= np.minimum(1.0, played / np.maximum(phases.sum(axis=1), 1e-12))[:, None]   # very fast: no diastasis
    phases[:, 2] = played - phases.sum(axis=1)
    start = np.concatenate([np.zeros((len(rr), 1)), np.cumsum(phases, axis=1)], axis=1)
    return start, np.concatenate([phases, np.full((len(rr), 1), np.inf)], axis=1)


def make_motion(config: MotionConfig) -> Motion:
    """Draw a motion's random parts from its seed (each motion from its own stream) and load its
    profile (ScenarioError if the file is bad)."""
    drawn = {"centre": np.asarray(config.centre, dtype=float)}
    if (b := config.breathing) is not None:
        rng = np.random.default_rng((config.seed, 1))
        clock = _draw_clock(b.rhythm, rng)
        gains = _gains(rng, b.amplitude_variability)
        jitter = _variability(rng, b.rhythm.cycle_variability)
        clock = replace(clock, starts=_schedule(clock, jitter, config.horizon_s))
        drawn.update(breathing=clock, gains=gains, direction=_unit(b.direction, "direction"),
                     axis=_unit(b.axis, "axis"))
    if (h := config.heartbeat) is not None:
        rng = np.random.default_rng((config.seed, 2))
        clock = _draw_clock(h.rhythm, rng)
        sign = np.where(rng.uniform(size=3) < 0.5, -1.0, 1.0)
        alpha = rng.uniform(0.2, 0.45, 3)
        beta = alpha * rng.uniform(0.5, 0.8, 3)
        knots = np.stack([np.zeros(3), np.ones(3), alpha, beta, np.zeros(3), np.zeros(3)], axis=1)
        gains = _gains(rng, h.amplitude_variability)
        draw = rng.uniform(size=MAX_CYCLES)
        beats = np.where(draw < h.early_probability, EARLY,
                         np.where(draw < h.early_probability + h.skip_probability, SKIPPED, NORMAL))
        jitter = _variability(rng, h.rhythm.cycle_variability)
        breathing = drawn.get("breathing")

        def sinus_arrhythmia(t: float) -> float:
            if breathing is None or h.rsa == 0:
                return 0.0
            _, tau, duration = _cycles(breathing, np.asarray(t, dtype=float))
            return -h.rsa * (2.0 * float(_breathing_curve(b, tau, duration)) - 1.0)

        starts = _schedule(clock, jitter, config.horizon_s, sinus_arrhythmia)
        segment_start, segment_length = _segments(starts, beats, h)
        drawn.update(heart=replace(clock, starts=starts), heart_knots=knots, heart_gains=gains,
                     heart_amplitude=sign * np.asarray(h.peak_to_peak, dtype=float),
                     segment_start=segment_start, segment_length=segment_length)
    if config.profile is not None:
        drawn["profile"] = load_profile(config.profile)
    return Motion(config, **drawn)


def _drift_integral(c: Clock, t: np.ndarray) -> np.ndarray:
    """D(t) = int_0^t (1 + delta)."""
    w = 2 * np.pi * c.drift_nu_hz
    return t + np.sum(c.drift_c / w * (np.cos(c.drift_beta) - np.cos(w * t[..., None] + c.drift_beta)), axis=-1)


def _phase(c: Clock, t) -> np.ndarray:
    """The mean phase theta(t) = theta0 + 2 pi f0 (D(t) + s max(0, D(t) - D(t_s))), rad."""
    t = np.asarray(t, dtype=float)
    r, d = c.rhythm, _drift_integral(c, t)
    if r.step != 0 and math.isfinite(r.step_time_s):
        d = d + r.step * np.maximum(0.0, d - _drift_integral(c, np.asarray(r.step_time_s)))
    return c.phase0 + 2 * np.pi * r.rate_hz * d


def _rate_hz(c: Clock, t) -> np.ndarray:
    """f(t) = f0 (1 + delta(t)) (1 + s H(t - t_s)), Hz."""
    t = np.asarray(t, dtype=float)
    r = c.rhythm
    delta = np.sum(c.drift_c * np.sin(2 * np.pi * c.drift_nu_hz * t[..., None] + c.drift_beta), axis=-1)
    return r.rate_hz * (1 + delta) * np.where(t >= r.step_time_s, 1 + r.step, 1.0)


def _breathing_curve(b: Breathing, tau: np.ndarray, duration: np.ndarray) -> np.ndarray:
    """sin^2n(pi w) in [0, 1], tau s into a breath of duration s (the nominal breath, before its depth)."""
    u, f = tau / duration, b.inhale_fraction
    w = np.where(u < f, u / (2 * f), 0.5 + (u - f) / (2 * (1 - f)))
    return np.sin(np.pi * w) ** (2 * b.n)


def _breathing(m: Motion, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Breathing translation (..., 3) m and rotation angle (...,) rad."""
    b = m.config.breathing
    k, tau, duration = _cycles(m.breathing, t)
    g = m.gains[k] * _breathing_curve(b, tau, duration)
    return b.peak_to_peak * g[..., None] * m.direction, b.rotation * g


def _heart(m: Motion, t: np.ndarray) -> np.ndarray:
    """Heart translation (..., 3) m: knots joined by raised cosines over the beat's segments."""
    k, tau, _ = _cycles(m.heart, t)
    j = np.sum(tau[..., None] >= m.segment_start[k], axis=-1) - 1
    s = np.minimum((tau - m.segment_start[k, j]) / m.segment_length[k, j], 1.0)
    ease = (0.5 - 0.5 * np.cos(np.pi * s))[..., None]
    a, b = np.moveaxis(m.heart_knots[:, j], 0, -1), np.moveaxis(m.heart_knots[:, j + 1], 0, -1)
    return m.heart_gains[k][..., None] * m.heart_amplitude * (a + (b - a) * ease)


def _replay(p: Profile, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Looped linear interpolation: translation (..., 3) m, rotation vector (..., 3) rad."""
    tau = p.t[0] + np.mod(t - p.t[0], p.t[-1] - p.t[0])
    i = np.clip(np.searchsorted(p.t, tau, side="right") - 1, 0, len(p.t) - 2)
    s = ((tau - p.t[i]) / (p.t[i + 1] - p.t[i]))[..., None]
    return (1 - s) * p.translation[i] + s * p.translation[i + 1], (1 - s) * p.rotation[i] + s * p.rotation[i + 1]


def _rotation_matrix(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula for rotation vectors (..., 3) -> (..., 3, 3)."""
    th2 = np.sum(r * r, axis=-1)[..., None, None]
    small = th2 < 1e-12
    th = np.sqrt(np.where(small, 1.0, th2))
    a = np.where(small, 1 - th2 / 6, np.sin(th) / th)
    b = np.where(small, 0.5 - th2 / 24, (1 - np.cos(th)) / (th * th))
    K = np.zeros(r.shape + (3,))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    return np.eye(3) + a * K + b * (K @ K)


def parts(m: Motion, t) -> Parts:
    """Ground-truth parts of the motion at times t (scalar or array, s)."""
    t = np.asarray(t, dtype=float)
    zero = np.zeros(t.shape + (3,))
    breathing, heart, replay, rotvec = zero, zero, zero, zero
    R = np.broadcast_to(np.eye(3), t.shape + (3, 3))
    if m.breathing is not None:
        breathing, angle = _breathing(m, t)
        R = _rotation_matrix(angle[..., None] * m.axis)
    if m.heart is not None:
        heart = _heart(m, t)
    if m.profile is not None:
        replay, rotvec = _replay(m.profile, t)
        R = _rotation_matrix(rotvec) @ R
    return Parts(breathing + heart + replay, R, breathing, heart, replay)


def displacement(m: Motion, t) -> np.ndarray:
    """rMo(t): the organ's pose in its rest pose, (4, 4) or (..., 4, 4) for an array of times."""
    p = parts(m, t)
    M = np.zeros(p.translation.shape[:-1] + (4, 4))
    M[..., :3, :3] = p.rotation
    M[..., :3, 3] = p.translation + m.centre - p.rotation @ m.centre
    M[..., 3, 3] = 1.0
    return M


def _cycle_phase(c: Clock, t) -> np.ndarray:
    k, tau, duration = _cycles(c, np.asarray(t, dtype=float))
    return 2 * np.pi * (k + tau / duration)


def rhythms(m: Motion, t) -> Rhythms:
    """Mean rates and cycle phases of the breathing and heart rhythms at times t."""
    b, h = m.breathing, m.heart
    return Rhythms(None if b is None else _rate_hz(b, t), None if h is None else _rate_hz(h, t),
                   None if b is None else _cycle_phase(b, t), None if h is None else _cycle_phase(h, t))


def load_profile(path) -> Profile:
    """Read a CSV profile: a header t,x,y,z or t,x,y,z,rx,ry,rz, then at least two rows of
    numbers with times increasing. Any defect is a one-line ScenarioError naming the file and the
    row (its line number) or column."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such motion profile") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read the motion profile ({exc})".splitlines()[0]) from None
    rows = [(n, line) for n, line in enumerate(lines, 1) if line.strip()]
    expected = "the header t,x,y,z or t,x,y,z,rx,ry,rz"
    if not rows:
        raise ScenarioError(f"{path}: empty, expected {expected}")
    header = tuple(c.strip().lower() for c in rows[0][1].split(","))
    if header not in (COLUMNS[:4], COLUMNS):
        raise ScenarioError(f"{path}: row {rows[0][0]}: expected {expected}, got {rows[0][1].strip()[:60]!r}")
    values = []
    for n, line in rows[1:]:
        cells = line.split(",")
        if len(cells) != len(header):
            raise ScenarioError(f"{path}: row {n}: expected {len(header)} values ({','.join(header)}), "
                                f"got {len(cells)}")
        row = []
        for name, cell in zip(header, cells):
            try:
                x = float(cell)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                raise ScenarioError(f"{path}: row {n}, column {name}: expected a finite number, "
                                    f"got {cell.strip()[:30]!r}")
            row.append(x)
        if values and row[0] <= values[-1][0]:
            raise ScenarioError(f"{path}: row {n}, column t: expected times increasing, "
                                f"got {row[0]:g} after {values[-1][0]:g}")
        values.append(row)
    if len(values) < 2:
        raise ScenarioError(f"{path}: expected at least 2 rows of samples after the header, got {len(values)}")
    a = np.array(values)
    rotation = a[:, 4:7] if a.shape[1] == 7 else np.zeros((len(a), 3))
    return Profile(str(path), a[:, 0], a[:, 1:4], rotation)
