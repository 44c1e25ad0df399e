"""Harmonic disturbance prediction on synthetic physiological motion (issue: harmonic disturbance
predictor; seed 003, "Physiological motions compensation"): breathing and heartbeat sampled at
500 Hz, the tracked fundamentals must lock, the Kalman oscillator bank must predict 10 ms ahead
within 5% of the motion's RMS, beat the baselines, and follow a +10% heart-rate step. Then the
same over the physiological range on world/motion.py's heart (not the bank's model class: a
wall-motion waveform with every harmonic, beat-to-beat variability): no octave error, locked,
a rate step of +-15% re-locked.

Motion, metres: breathing 12 mm peak to peak at 0.25 Hz, Lujan's z(t) = -b cos^(2n)(pi t / T);
heartbeat 10 mm peak to peak at 1.2 Hz (+10% from STEP_S on, phase continuous), 6 harmonics of
random amplitudes (1/k scale) and phases; white measurement noise 0.05 mm. Errors are against
the noise-free motion; "RMS of the signal" is its RMS about its mean. The trackers start off the
true rates (breathing +12%, heart -17%)."""
import time
from dataclasses import replace

import numpy as np
import pytest

from surgisim.prediction.baselines import LastSample, Repetitive
from surgisim.prediction.bands import BREATHING, HEART, butterworth, filter_step
from surgisim.prediction.harmonic import HarmonicPredictor, OscillatorBank
from surgisim.prediction.period import AutocorrelationTracker

DT = 1 / 500
DURATION_S = 30.0
STEP_S = 20.0
F_BREATH, F_HEART, RATE_STEP = 0.25, 1.2, 0.10
HORIZONS_S = (0.01, 0.02)
SETTLED_S = 14.0  # both rates locked by then: errors over [SETTLED_S, STEP_S) and [STEP_S + RECOVER_S, end)
RECOVER_S = 4.0  # the step test compares [STEP_S - RECOVER_S, STEP_S) with [STEP_S + RECOVER_S, end)


def motion(seed: int, n: int, breath_m: float = 12e-3):
    """(t, true disturbance, measured disturbance, true heart rate Hz), metres and seconds;
    breath_m is Lujan's b, the breathing's peak to peak."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(DURATION_S / DT))) * DT
    breath = -breath_m * np.cos(np.pi * t * F_BREATH) ** (2 * n)
    rate = np.where(t < STEP_S, F_HEART, F_HEART * (1 + RATE_STEP))
    phase = 2 * np.pi * np.cumsum(rate) * DT
    k = np.arange(1, 7)[:, None]
    heart = (rng.uniform(0.5, 1.0, (6, 1)) / k * np.sin(k * phase + rng.uniform(0, 2 * np.pi, (6, 1)))).sum(0)
    truth = breath + 10e-3 * heart / np.ptp(heart)
    return t, truth, truth + rng.normal(0.0, 5e-5, t.size), rate


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x**2)))


def settled_at(t: np.ndarray, estimate: np.ndarray, truth: np.ndarray, tol: float = 0.02) -> float:
    """Time after t[0] from which estimate stays within tol (relative) of truth to the end of t."""
    off = np.nonzero(np.abs(estimate / truth - 1) > tol)[0]
    if not off.size:
        return 0.0
    return float(t[off[-1] + 1] - t[0]) if off[-1] + 1 < t.size else np.inf


@pytest.fixture(scope="module", params=[(0, 3), (1, 2)], ids=["seed0-cos6", "seed1-cos4"])
def run(request):
    seed, n = request.param
    t, truth, z, rate = motion(seed, n)
    bands = (replace(BREATHING, f0_hz=0.28), replace(HEART, f0_hz=1.0))
    predictor = HarmonicPredictor(OscillatorBank(), bands, DT)
    last, repetitive = LastSample(), Repetitive(DT, max_period_s=1 / HEART.f_min_hz)
    omegas = np.zeros((t.size, 2))
    kf, base = np.zeros((t.size, len(HORIZONS_S))), np.zeros((t.size, 2, len(HORIZONS_S)))
    cost = 0.0
    for i, s in enumerate(z):
        start = time.perf_counter()
        predictor.update(s)
        kf[i, 0] = predictor.predict(HORIZONS_S[0])
        cost += time.perf_counter() - start
        kf[i, 1] = predictor.predict(HORIZONS_S[1])
        omegas[i] = predictor.omegas
        last.update(s)
        repetitive.update(s)
        period = 2 * np.pi / omegas[i, 1]  # the tracked heart period
        for j, h in enumerate(HORIZONS_S):
            base[i, :, j] = last.predict(h), repetitive.predict(h, period)
    errors = {}
    for j, h in enumerate(HORIZONS_S):
        ahead = int(round(h / DT))
        for name, pred in (("kf", kf[:, j]), ("last", base[:, 0, j]), ("repetitive", base[:, 1, j])):
            e = np.full(t.size, np.nan)
            e[:-ahead] = pred[:-ahead] - truth[ahead:]
            errors[name, h] = e / truth.std()
    pre = (t >= SETTLED_S) & (t < STEP_S)
    just_before = (t >= STEP_S - RECOVER_S) & (t < STEP_S)
    post = (t >= STEP_S + RECOVER_S) & (t < DURATION_S - max(HORIZONS_S))
    print(f"\nseed {seed}, cos^{2 * n}: update + 10 ms predict: {1e6 * cost / t.size:.0f} us per sample")
    return dict(t=t, f=omegas / (2 * np.pi), rate=rate, errors=errors, pre=pre, just_before=just_before, post=post)


def test_fundamentals_lock(run):
    t, f, before = run["t"], run["f"], run["t"] < STEP_S
    breath_s = settled_at(t[before], f[before, 0], np.full(before.sum(), F_BREATH))
    heart_s = settled_at(t[before], f[before, 1], run["rate"][before])
    print(f"within 2% from: breathing {breath_s:.2f} s, heart {heart_s:.2f} s")
    assert breath_s < 11.0
    assert heart_s < SETTLED_S
    after = t >= STEP_S + RECOVER_S
    assert np.abs(f[after, 0] / F_BREATH - 1).max() < 0.02


def test_prediction_error(run):
    e = run["errors"]
    for h in HORIZONS_S:
        print(f"{1e3 * h:.0f} ms ahead, RMS error / RMS signal: kf {rms(e['kf', h][run['pre']]):.2%} (before the step), "
              f"{rms(e['kf', h][run['post']]):.2%} (after); last sample {rms(e['last', h][run['pre']]):.2%}, "
              f"repetitive {rms(e['repetitive', h][run['pre']]):.2%}")
    settled = run["pre"] | run["post"]
    assert rms(e["kf", 0.01][settled]) <= 0.05
    assert rms(e["kf", 0.02][settled]) <= 0.05


def test_beats_baselines(run):
    settled = run["pre"] | run["post"]
    kf = rms(run["errors"]["kf", 0.01][settled])
    assert kf < 0.25 * rms(run["errors"]["last", 0.01][settled])
    assert kf < 0.25 * rms(run["errors"]["repetitive", 0.01][settled])


def test_repetitive_baseline_on_periodic_motion():
    """The repetitive baseline is no straw man: on the heartbeat alone, at its true period and
    before the rate step, it predicts 10 ms ahead at about the noise level (the breathing, not
    a period of the heart, is what defeats it on the full motion)."""
    t, truth, z, _ = motion(0, 3, breath_m=0.0)
    repetitive = Repetitive(DT, max_period_s=1.0)
    pred = np.zeros(t.size)
    for i, s in enumerate(z):
        repetitive.update(s)
        pred[i] = repetitive.predict(0.01, 1 / F_HEART)
    window = (t >= 2.0) & (t < STEP_S - 0.01)
    error = rms((pred - np.roll(truth, -5))[window]) / truth.std()
    print(f"repetitive, heartbeat alone, 10 ms ahead: {error:.2%} of RMS")
    assert error < 0.03


@pytest.mark.parametrize("kind", ["lowpass", "highpass"])
def test_prefilter_cutoff(kind):
    """The trackers' prefilter passes a sine at its cutoff at -3 dB (Butterworth, orders 2 and 4)."""
    t = np.arange(20000) * DT
    for order in (2, 4):
        sos, state = butterworth(kind, 0.6, DT, order), np.zeros((order // 2, 2))
        y = np.array([filter_step(sos, state, v) for v in np.sin(2 * np.pi * 0.6 * t)])
        assert abs(np.abs(y[10000:]).max() - np.sqrt(0.5)) < 0.005


def test_heart_rate_step(run):
    t, f, after = run["t"], run["f"], run["t"] >= STEP_S
    follow_s = settled_at(t[after], f[after, 1], run["rate"][after])
    beats = follow_s * F_HEART * (1 + RATE_STEP)
    e = run["errors"]["kf", 0.01]
    transient = (t >= STEP_S) & (t < STEP_S + RECOVER_S)
    before, post = rms(e[run["just_before"]]), rms(e[run["post"]])
    print(f"heart rate within 2% of the new rate {follow_s:.2f} s ({beats:.2f} beats) after the step; 10 ms error "
          f"{before:.2%} in the {RECOVER_S:.0f} s before, {rms(e[transient]):.2%} in the {RECOVER_S:.0f} s after, {post:.2%} then")
    assert beats < 2.0
    assert post < 1.2 * before


# --- over the physiological range, on world/motion.py's heart ------------------------------------
RANGE_DT = 1 / 250          # heart_tracking's laser frames
RANGE_STEP_S, RANGE_END_S = 16.0, 24.0


def tracked_heart(heart_hz: float, breathing_hz: float, step: float, seed: int) -> dict:
    """The vertical row of heart_tracking's predictor (3 + 6 harmonics, its process noise and
    bias, nominal 0.25 / 1.2 Hz) on a heart of heart_hz with a rate step at RANGE_STEP_S, breathing
    12 mm, 0.1 mm noise, 250 Hz; per sample the tracked heart rate, the lock, the true mean rate."""
    from surgisim.world.motion import Breathing, Heartbeat, MotionConfig, Rhythm, make_motion, parts, rhythms
    from surgisim.tasks.heart import Tracking

    heart = Heartbeat(Rhythm(heart_hz, step=step, step_time_s=RANGE_STEP_S, cycle_variability=0.015),
                      peak_to_peak=(0.004, 0.004, 0.010))
    m = make_motion(MotionConfig(Breathing(Rhythm(breathing_hz), peak_to_peak=0.012, direction=(0, 0.5, 1)), heart,
                                 seed=seed, horizon_s=RANGE_END_S + 1))
    t = np.arange(0.0, RANGE_END_S, RANGE_DT)
    fade = np.clip(t - 0.5, 0.0, 1.0)
    truth = parts(m, t).translation[:, 2] * fade * fade * (3 - 2 * fade)
    z = truth + np.random.default_rng(seed).normal(0.0, 1e-4, t.size)
    bands = (replace(BREATHING, f0_hz=0.25), replace(HEART, f0_hz=1.2))
    predictor = HarmonicPredictor(OscillatorBank(harmonics=(3, 6), process_std=(5e-5, 4.5e-4), bias_std=Tracking().bias_std), bands, RANGE_DT)
    f, locked, ahead = np.zeros(t.size), np.zeros(t.size, bool), np.zeros(t.size)
    for i, s in enumerate(z):
        predictor.update(s)
        f[i], locked[i], ahead[i] = predictor.omegas[1] / (2 * np.pi), predictor.locked, predictor.predict(0.008)
    error = np.full(t.size, np.nan)
    error[:-2] = ahead[:-2] - truth[2:]
    return dict(t=t, f=f, locked=locked, true=rhythms(m, t).heart_hz, error=error / truth[t > 3].std(), heart_hz=heart_hz)


@pytest.fixture(scope="module", params=[(0.8, 0.2, 0.15), (1.1, 0.3, -0.15), (1.4, 0.25, 0.15), (1.7, 0.2, -0.15),
                                        (2.0, 0.3, 0.15)], ids=lambda p: f"{p[0]}Hz-{p[1]}Hz-step{p[2]:+}")
def heart_range(request):
    heart_hz, breathing_hz, step = request.param
    return tracked_heart(heart_hz, breathing_hz, step, seed=round(10 * heart_hz))


def test_no_octave_error_over_the_heart_range(heart_range):
    """From 5 s on, locked means the rate is right: never on a half, a third or twice it (errors
    of 50%, 67%, 100%; at most 17% measured over this range, at a step; before, while the
    breathing's harmonics are still being learnt, a 1.4 Hz heart locked on half its rate for
    0.5 s); a lock held most of the time after 8 s (64-100% measured: 64% at 0.8 Hz, where the
    heart sits on the breathing's 4th harmonic); the median rate error while locked within 3%
    (the beats vary by 1.5% beat to beat; 1.0-1.9% measured)."""
    r = heart_range
    late = r["locked"] & (r["t"] >= 5.0)
    ratio = r["f"][late] / r["true"][late]
    assert np.all(np.abs(ratio - 1) < 0.4), (ratio.min(), ratio.max())
    assert r["locked"][r["t"] >= 8.0].mean() > 0.45
    assert np.median(np.abs(ratio - 1)) < 0.03


def test_prediction_over_the_heart_range(heart_range):
    """8 ms ahead (heart_tracking's lead), from 10 s to the step: within 10% of the motion's RMS
    (2.2-4.6% measured over this range)."""
    r = heart_range
    window = (r["t"] >= 10.0) & (r["t"] < RANGE_STEP_S)
    assert rms(r["error"][window]) < 0.1


def test_a_fifteen_percent_rate_step_is_relocked(heart_range):
    """From 3 s after a +-15% step: locked most of the time (74-100% measured), the median rate
    error while locked within 3% of the new rate (0.7-1.9% measured)."""
    r = heart_range
    after = r["t"] >= RANGE_STEP_S + 3.0
    ok = r["locked"][after]
    assert ok.mean() > 0.55
    assert np.median(np.abs(r["f"][after][ok] / r["true"][after][ok] - 1)) < 0.03


def test_a_fifteen_percent_rate_step_keeps_the_lock_from_1_4_hz(heart_range):
    """Locked, the tracker keeps its lock through the step while its rate moves (2 of the last 3
    estimates agreeing): locked all of the 3 s after a +-15% step at 1.4, 1.7 and 2.0 Hz (1.00
    measured each; also at 1.2 Hz with +10%). Below, where the heart sits on the breathing's
    harmonics, the lock comes and goes before the step too (0.5-0.9 of the time)."""
    r = heart_range
    if r["heart_hz"] < 1.4:
        pytest.skip("the lock comes and goes on the breathing's harmonics at this rate, step or not")
    window = (r["t"] >= RANGE_STEP_S) & (r["t"] < RANGE_STEP_S + 3.0)
    assert r["locked"][window].mean() >= 0.9


class _SetRate:
    """A tracker whose rate the test sets (update and coast do nothing)."""

    def __init__(self, hz: float):
        self.omega, self.locked = 2 * np.pi * hz, True

    def update(self, sample: float) -> None:
        pass

    def coast(self) -> None:
        pass


def _moved_bank_error(nominal_hz: float, true_hz: float) -> tuple[float, int]:
    """A 3-harmonic bank at nominal_hz over a two-harmonic breath at true_hz (5 and 1.5 mm), moved
    to true_hz at 10 s: its RMS error (m) 0.1 s ahead 3-5 s after the move, and its reopened count."""
    dt, lead = 0.04, 0.1
    tracker = _SetRate(nominal_hz)
    bank = HarmonicPredictor(OscillatorBank(harmonics=(3,), process_std=(5e-5,)), (BREATHING,), dt, [tracker])

    def breath(t):
        return 0.005 * np.sin(2 * np.pi * true_hz * t) + 0.0015 * np.sin(4 * np.pi * true_hz * t + 1.0)

    errors = []
    for t in np.arange(0.0, 15.0, dt):
        if t >= 10.0:
            tracker.omega = 2 * np.pi * true_hz
        bank.update(breath(t))
        if 13.0 <= t < 15.0:
            errors.append(bank.predict(lead) - breath(t + lead))
    return float(np.sqrt(np.mean(np.square(errors)))), bank.reopened


def test_a_rate_jump_reopens_a_band_whose_harmonics_moved():
    """Run on 0.27 Hz, the bank followed a 0.45 Hz breath with its second state (0.54 Hz) and its
    second harmonic with its third; moved to 0.45 Hz, the band is reopened, and 3-5 s later it
    predicts 0.1 s ahead within 0.1 mm of 5 mm (0.05 measured; 0.17 with nothing reopened, the
    content drained through the process noise). A 7% move (0.27 to 0.25 Hz) keeps every state."""
    error, reopened = _moved_bank_error(0.27, 0.45)
    assert reopened == 1
    assert error < 1e-4
    assert _moved_bank_error(0.27, 0.25)[1] == 0
