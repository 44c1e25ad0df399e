"""Physiological motion: rates, amplitudes, waveform shape, cycle-to-cycle variability, rate steps,
arrhythmia, replay."""
import importlib.util

import numpy as np
import pytest

from conftest import rotation_angle
from surgisim import ROOT
from surgisim.errors import ScenarioError
from surgisim.world.motion import (Breathing, Heartbeat, MotionConfig, Rhythm, displacement, load_profile,
                                   make_motion, parts, rhythms)

PROFILE = ROOT / "phantoms" / "breathing_profile.csv"


def up_crossings(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Times where y crosses 0 upward (linear interpolation between samples)."""
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def mid_crossings(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Times where x crosses its mid-range upward."""
    return up_crossings(x - (x.max() + x.min()) / 2, t)


def fft_rate_hz(x: np.ndarray, dt: float, lo: float, hi: float) -> float:
    """Frequency of the largest spectral peak in [lo, hi] Hz (Hann window, zero padding, parabolic fit)."""
    n = 1 << 20
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(len(x)), n))
    f = np.fft.rfftfreq(n, dt)
    band = np.flatnonzero((f >= lo) & (f <= hi))
    k = band[np.argmax(spec[band])]
    a, b, c = np.log(spec[k - 1:k + 2])
    return float(f[k] + 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0]))


def breathing_only(**kw) -> MotionConfig:
    return MotionConfig(breathing=Breathing(**kw))


def heart_only(**kw) -> MotionConfig:
    return MotionConfig(breathing=None, heartbeat=Heartbeat(**kw))


def test_breathing_peak_to_peak_rate_and_fast_inhale():
    b = Breathing(rhythm=Rhythm(0.3, drift=0.0), peak_to_peak=0.012, n=3, amplitude_variability=0.0)
    m = make_motion(MotionConfig(breathing=b, seed=4))
    t = np.arange(0.0, 60.0, 0.005)
    s = parts(m, t).breathing @ m.direction     # along the inhale direction
    assert abs(np.ptp(s) / 0.012 - 1) < 0.02
    crossings = mid_crossings(s, t)
    assert abs(1 / np.mean(np.diff(crossings)) / 0.3 - 1) < 0.01
    assert abs(fft_rate_hz(s, 0.005, 0.2, 0.4) / 0.3 - 1) < 0.01

    def rise_fall(sig):
        """Mean 10->90% rise time (inhale) and 90->10% fall time (exhale) over whole breaths."""
        level = sig / sig.max()
        up10, up90 = up_crossings(level - 0.1, t), up_crossings(level - 0.9, t)
        dn90, dn10 = up_crossings(0.9 - level, t), up_crossings(0.1 - level, t)
        rise = [up90[up90 > a][0] - a for a in up10[:-1]]
        fall = [dn10[dn10 > a][0] - a for a in dn90[:-1]]
        return np.mean(rise), np.mean(fall)

    rise, fall = rise_fall(s)
    assert abs(rise / fall - 0.5) < 0.02            # inhale_fraction 1/3: ratio f / (1 - f)
    sym = make_motion(MotionConfig(breathing=Breathing(rhythm=b.rhythm, n=3, inhale_fraction=0.5,
                                                       amplitude_variability=0.0), seed=4))
    rise, fall = rise_fall(parts(sym, t).breathing @ sym.direction)
    assert abs(rise / fall - 1) < 0.02


def test_symmetric_breathing_is_lujans_curve():
    """inhale_fraction 1/2, no drift: b cos^2n(pi t / T - phi) exactly, phi from the drawn phase."""
    b = Breathing(rhythm=Rhythm(0.25, drift=0.0), peak_to_peak=0.01, n=2, inhale_fraction=0.5,
                  amplitude_variability=0.0)
    m = make_motion(MotionConfig(breathing=b, seed=9))
    t = np.linspace(0.0, 20.0, 2001)
    phi = np.pi / 2 - rhythms(m, 0.0).breathing_phase / 2
    lujan = 0.01 * np.cos(np.pi * 0.25 * t - phi) ** 4
    assert np.max(np.abs(parts(m, t).breathing @ m.direction - lujan)) < 1e-12


def test_breath_to_breath_amplitude_varies_as_configured():
    b = Breathing(rhythm=Rhythm(0.25, drift=0.0), peak_to_peak=0.01, amplitude_variability=0.1)
    m = make_motion(MotionConfig(breathing=b, seed=2))
    t = np.arange(0.0, 600.0, 0.02)
    s = parts(m, t).breathing @ m.direction
    breath = np.floor(rhythms(m, t).breathing_phase / (2 * np.pi)).astype(int)
    peaks = np.array([s[breath == k].max() for k in np.unique(breath)[1:-1]]) / 0.01
    assert len(peaks) > 140
    assert abs(np.std(peaks) - 0.1) < 0.02 and abs(np.mean(peaks) - 1) < 0.03
    new_breath = np.diff(breath) != 0
    assert np.max(np.abs(np.diff(s)[new_breath])) < 1e-3 * np.max(np.abs(np.diff(s)))   # no jump between breaths


def test_rotation_is_proper_small_and_in_phase_about_the_centre():
    centre = np.array([0.01, -0.02, 0.03])
    m = make_motion(MotionConfig(heartbeat=Heartbeat(), centre=tuple(centre), seed=5))
    t = np.linspace(0.0, 30.0, 3001)
    M, p = displacement(m, t), parts(m, t)
    R = M[:, :3, :3]
    assert np.max(np.abs(np.linalg.det(R) - 1)) < 1e-12
    assert np.max(np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3))) < 1e-12
    angle = rotation_angle(R)
    assert 0.02 < angle.max() < np.radians(3.0)       # 2 degrees at a nominal breath, gains up to 1.25
    g = p.breathing @ m.direction / 0.010
    assert np.max(np.abs(angle - np.radians(2.0) * g)) < 1e-9     # in phase with the breathing
    assert np.allclose(M[:, :3, 3] + R @ centre, centre + p.translation, atol=1e-15)   # the centre moves by p
    assert np.allclose(p.translation, p.breathing + p.heart, atol=1e-15)


def regular_heart(rate_hz: float, **kw) -> MotionConfig:
    """A heart with no variability at all (exactly periodic), seed 0."""
    return heart_only(rhythm=Rhythm(rate_hz, drift=0.0), amplitude_variability=0.0, **kw)


def test_heartbeat_peak_to_peak_per_axis_and_harmonics_beyond_the_predictors():
    ptp = np.array([0.004, 0.007, 0.010])
    m = make_motion(regular_heart(1.25, peak_to_peak=tuple(ptp)))
    t = np.arange(16000) * 0.002                                  # 32 s: 40 whole beats at 500 Hz
    h = parts(m, t).heart
    assert np.max(np.abs(np.ptp(h, axis=0) / ptp - 1)) < 0.01
    power = np.abs(np.fft.rfft(h - h.mean(axis=0), axis=0)) ** 2     # harmonic k falls on bin 40 k
    share = power[40 * np.arange(1, 25)] / power[1:].sum(axis=0)
    assert np.all(share[:4] > 0.005)                              # several harmonics with real power per axis
    assert np.all(share[6:].sum(axis=0) > 2e-4)                   # more than a 6-harmonic bank models
    assert np.all(share.sum(axis=0) > 1 - 1e-6)                   # a line spectrum: periodic beats


def beat_peaks(m, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per whole beat: its start (s) and the time of its largest excursion on the largest axis (s)."""
    h = parts(m, t).heart
    axis = np.argmax(np.ptp(h, axis=0))
    beat = np.floor(rhythms(m, t).heart_phase / (2 * np.pi)).astype(int)
    starts, peaks = [], []
    for k in np.unique(beat)[1:-1]:
        i = np.flatnonzero(beat == k)
        starts.append(t[i[0]])
        peaks.append(t[i[np.argmax(np.abs(h[i, axis]))]])
    return np.array(starts), np.array(peaks)


def test_a_faster_heart_shortens_the_diastole_more_than_the_systole():
    """Systole (beat start to peak) and diastole (peak to the next start) at 60 and 120 bpm."""
    t = np.arange(0.0, 20.0, 0.0005)
    phases = {}
    for rate in (1.0, 2.0):
        starts, peaks = beat_peaks(make_motion(regular_heart(rate)), t)
        phases[rate] = np.mean(peaks - starts), np.mean(starts[1:] - peaks[:-1])
    systole, diastole = (phases[2.0][i] / phases[1.0][i] for i in (0, 1))
    assert phases[1.0][0] == pytest.approx(0.30, abs=0.01)         # systole_s at RR = 1 s
    assert systole > 0.65 and diastole < 0.5                        # sqrt(1/2) = 0.71 and 0.29 / 0.7 = 0.41


def test_rr_intervals_vary_beat_to_beat_with_sinus_arrhythmia():
    """RR intervals: relative std about the configured one, correlated beat to beat (AR(1)); with
    respiratory sinus arrhythmia alone, shorter toward peak inhale."""
    t = np.arange(0.0, 600.0, 0.002)
    jitter = make_motion(MotionConfig(breathing=None, heartbeat=Heartbeat(Rhythm(1.2, drift=0.0, cycle_variability=0.03)),
                                      seed=5))
    rr = np.diff(beat_peaks(jitter, t)[0])
    x = rr / rr.mean() - 1
    assert x.std() == pytest.approx(0.03, rel=0.15)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] == pytest.approx(0.5, abs=0.1)
    b = Breathing(rhythm=Rhythm(0.25, drift=0.0), amplitude_variability=0.0)
    rsa = make_motion(MotionConfig(breathing=b, heartbeat=Heartbeat(rhythm=Rhythm(1.2, drift=0.0), rsa=0.05), seed=5))
    starts = beat_peaks(rsa, t)[0]
    inhale = parts(rsa, starts[:-1]).breathing @ rsa.direction / b.peak_to_peak      # 0 at exhale, 1 at peak inhale
    assert np.corrcoef(np.diff(starts), inhale)[0, 1] < -0.9
    assert np.ptp(np.diff(starts)) * 1.2 == pytest.approx(0.1, rel=0.15)       # +-5%


def test_breath_periods_vary_breath_to_breath():
    b = Breathing(rhythm=Rhythm(0.25, drift=0.0, cycle_variability=0.1), amplitude_variability=0.0)
    m = make_motion(MotionConfig(breathing=b, seed=2, horizon_s=2000.0))
    t = np.arange(0.0, 2000.0, 0.01)
    c = mid_crossings(parts(m, t).breathing @ m.direction, t)
    period = np.diff(c)
    assert period.mean() == pytest.approx(4.0, rel=0.02) and period.std() / period.mean() == pytest.approx(0.1, rel=0.2)


@pytest.mark.parametrize("which", ["breathing", "heart"])
def test_rate_step_changes_the_rate_by_ten_percent_without_a_jump(which):
    rate_hz = 0.25 if which == "breathing" else 1.2

    def motion(rhythm):
        if which == "breathing":
            return make_motion(breathing_only(rhythm=rhythm, amplitude_variability=0.0))
        return make_motion(heart_only(rhythm=rhythm, amplitude_variability=0.0))

    dt = 0.002
    t = np.arange(0.0, 80.0, dt)
    speed = np.linalg.norm(np.diff(getattr(parts(motion(Rhythm(rate_hz, drift=0.0)), t), which), axis=0), axis=1)
    window = (t[1:] > 35.0) & (t[1:] < 45.0)
    t_step = t[1:][window][np.argmax(speed[window])]              # step while the organ moves fastest
    m = motion(Rhythm(rate_hz, drift=0.0, step=0.1, step_time_s=t_step))
    x = getattr(parts(m, t), which)
    axis = np.argmax(np.ptp(x, axis=0))
    if which == "breathing":
        c = mid_crossings(x[:, axis], t)
        ratio = np.mean(np.diff(c[c < t_step])) / np.mean(np.diff(c[c > t_step]))
    else:
        lo, hi = (t >= 5.0) & (t < t_step), t >= t_step + 5.0
        ratio = fft_rate_hz(x[hi, axis], dt, 1.0, 1.6) / fft_rate_hz(x[lo, axis], dt, 1.0, 1.6)
    assert abs(ratio - 1.1) < 0.01
    rate = getattr(rhythms(m, np.array([t_step - dt, t_step])), f"{which}_hz")
    assert np.allclose(rate / rate_hz, [1.0, 1.1])
    jumps = np.linalg.norm(np.diff(x, axis=0), axis=1)
    near, normal = np.abs(t[1:] - t_step) < 0.05, jumps[t[1:] < t_step - 1.0].max()
    assert 0.9 * normal < jumps[near].max() < 1.15 * normal       # the phase is continuous


def test_drift_is_bounded_and_the_cycles_integrate_the_rate():
    b = Breathing(rhythm=Rhythm(0.25, drift=0.03, drift_period_s=30.0), amplitude_variability=0.0)
    m = make_motion(MotionConfig(breathing=b, heartbeat=Heartbeat(rhythm=Rhythm(1.2, drift=0.04), rsa=0.0), seed=3))
    t = np.arange(0.0, 300.0, 0.002)
    r = rhythms(m, t)
    for f, f0, bound, phase in ((r.breathing_hz, 0.25, 0.03, r.breathing_phase), (r.heart_hz, 1.2, 0.04, r.heart_phase)):
        assert np.max(np.abs(f / f0 - 1)) <= bound and np.ptp(f / f0) > 0.5 * bound   # drifts, bounded
        steps = np.pi * (f[1:] + f[:-1]) * 0.002                                   # trapezoidal 2 pi int f
        integral = np.concatenate([[0.0], np.cumsum(steps)])
        starts = np.flatnonzero(np.diff(np.floor(phase / (2 * np.pi))) > 0) + 1    # each cycle's first sample
        cycles = (integral[starts] - integral[starts[0]]) / (2 * np.pi)            # whole cycles of the mean rate
        assert np.max(np.abs(cycles - np.arange(len(starts)))) < 0.01
    c = mid_crossings(parts(m, t).breathing @ m.direction, t)   # measured breath by breath
    mean_rate = [r.breathing_hz[(t >= a) & (t < z)].mean() for a, z in zip(c[:-1], c[1:])]
    assert np.max(np.abs(1 / np.diff(c) / mean_rate - 1)) < 0.01


def test_arrhythmic_beats_early_and_skipped():
    h = Heartbeat(rhythm=Rhythm(1.2, drift=0.0), early_probability=0.1, skip_probability=0.1, prematurity=0.3)
    m = make_motion(MotionConfig(breathing=None, heartbeat=h, seed=8))
    t = np.arange(0.0, 400 / 1.2, 0.002)
    x = parts(m, t).heart
    beat = np.floor(rhythms(m, t).heart_phase / (2 * np.pi)).astype(int)
    at_rest = np.linalg.norm(x, axis=1) < 1e-12
    rest_share = np.array([at_rest[beat == k].mean() for k in np.unique(beat)[1:-1]])
    skipped, early = np.sum(rest_share > 0.95), np.sum((rest_share > 0.2) & (rest_share < 0.4))
    normal = np.sum(rest_share < 0.05)
    assert skipped + early + normal == len(rest_share)
    assert 20 <= skipped <= 60 and 20 <= early <= 60                 # 10% each of about 400 beats
    jumps = np.linalg.norm(np.diff(x, axis=0), axis=1)
    regular = make_motion(MotionConfig(breathing=None, heartbeat=Heartbeat(rhythm=h.rhythm), seed=8))
    normal_jump = np.linalg.norm(np.diff(parts(regular, t).heart, axis=0), axis=1).max()
    assert jumps.max() < 1.05 * normal_jump / (1 - 0.3)             # early beats play faster, never jump


def test_same_seed_same_motion_other_seed_other_motion():
    def config(seed):
        return MotionConfig(heartbeat=Heartbeat(early_probability=0.05, skip_probability=0.05), seed=seed)

    t = np.linspace(0.0, 60.0, 6001)
    a, b, c = (displacement(make_motion(config(s)), t) for s in (1, 1, 2))
    assert np.array_equal(a, b)
    assert np.max(np.abs(a[:, :3, 3] - c[:, :3, 3])) > 0.003


def test_replay_reproduces_samples_interpolates_and_loops():
    prof = load_profile(PROFILE)
    m = make_motion(MotionConfig(breathing=None, profile=PROFILE))
    p = parts(m, prof.t)
    assert np.max(np.abs(p.translation[:-1] - prof.translation[:-1])) < 1e-15
    assert np.max(np.abs(p.translation[-1] - prof.translation[0])) < 1e-15     # the loop restarts
    mid = parts(m, (prof.t[:-1] + prof.t[1:]) / 2).translation
    assert np.max(np.abs(mid - (prof.translation[:-1] + prof.translation[1:]) / 2)) < 1e-15
    period = prof.t[-1] - prof.t[0]
    assert np.max(np.abs(parts(m, prof.t[:-1] + 3 * period).translation - prof.translation[:-1])) < 1e-12
    angle = np.linalg.norm(prof.rotation, axis=1)
    R = parts(m, prof.t[:-1]).rotation
    assert np.max(np.abs(rotation_angle(R) - angle[:-1])) < 1e-12
    # the example: 8-14 mm of breathing, seamless loop, regenerated byte for byte by its script
    assert 0.008 < np.ptp(np.linalg.norm(prof.translation, axis=1)) < 0.014
    assert np.max(np.abs(prof.translation[-1] - prof.translation[0])) < 1e-6
    spec = importlib.util.spec_from_file_location("make_motion_profile", ROOT / "phantoms" / "make_motion_profile.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.profile_text() == PROFILE.read_text()


@pytest.mark.parametrize("text, expected", [
    (None, "no such motion profile"),
    ("", "empty, expected the header t,x,y,z or t,x,y,z,rx,ry,rz"),
    ("time,x,y,z\n0,0,0,0\n1,0,0,0\n", "row 1: expected the header"),
    ("t,x,y,z\n0,0,0,0\n1,0,0\n", "row 3: expected 4 values (t,x,y,z), got 3"),
    ("t,x,y,z,rx,ry,rz\n0,0,0,0,0,0,0\n1,0,abc,0,0,0,0\n", "row 3, column y: expected a finite number, got 'abc'"),
    ("t,x,y,z\n0,0,0,nan\n1,0,0,0\n", "row 2, column z: expected a finite number, got 'nan'"),
    ("t,x,y,z\n0,0,0,0\n1,0,0,0\n1,0,0,0\n", "row 4, column t: expected times increasing, got 1 after 1"),
    ("t,x,y,z\n0,0,0,0\n", "expected at least 2 rows of samples after the header, got 1"),
])
def test_malformed_profiles_give_one_line_errors(tmp_path, text, expected):
    path = tmp_path / "bad.csv"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ScenarioError) as err:
        make_motion(MotionConfig(profile=path))
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and expected in msg and "\n" not in msg


def test_invalid_parameters_are_named():
    for make, name in ((lambda: Rhythm(0.0), "rate_hz"), (lambda: Breathing(inhale_fraction=1.0), "inhale_fraction"),
                       (lambda: Breathing(direction=(0, 0, 0)), "direction"),
                       (lambda: Heartbeat(peak_to_peak=(0.01, 0.01)), "peak_to_peak"),
                       (lambda: Heartbeat(systole_s=0.9), "systole_s"),
                       (lambda: Rhythm(1.2, cycle_variability=0.5), "cycle_variability"),
                       (lambda: Heartbeat(early_probability=0.6, skip_probability=0.6), "skip_probability")):
        with pytest.raises(ValueError, match=name):
            make()


def test_moving_organ_ramps_in_and_carries_its_marks():
    """World side of the motion (world/phantom.py): still before start_s, the full motion after
    the ramp, attached bodies keep their pose in the organ frame."""
    from surgisim.world.phantom import MovingOrgan
    from surgisim.world.scene import Scene

    motion = make_motion(MotionConfig(Breathing(Rhythm(0.25, drift=0.0)), seed=3))
    scene = Scene()
    try:
        organ_body = scene.add_marker("box", (0.01, 0.01, 0.01), (1, 1, 1, 1))
        mark = scene.add_marker("box", (0.002, 0.002, 0.002), (0, 0, 1, 1))
        wMr = np.eye(4)
        wMr[:3, 3] = [0.01, 0.02, 0.0]
        wMb = np.eye(4)
        wMb[:3, 3] = [0.03, 0.0, 0.04]
        organ = MovingOrgan(scene, wMr, motion, start_s=1.0, ramp_s=2.0)
        organ.attach(mark, wMb)
        assert np.allclose(organ.pose(0.5), wMr)
        assert np.allclose(organ.pose(5.0), wMr @ displacement(motion, 5.0))
        assert 0 < np.linalg.norm(organ.pose(2.0)[:3, 3] - wMr[:3, 3]) < np.linalg.norm(
            (wMr @ displacement(motion, 2.0))[:3, 3] - wMr[:3, 3])
        wMo = organ.update(organ_body, 5.0)
        p, _ = scene.client.getBasePositionAndOrientation(mark)
        assert np.allclose(p, (wMo @ np.linalg.inv(wMr) @ wMb)[:3, 3], atol=1e-9)
    finally:
        scene.close()



def test_the_organ_evaluates_its_motion_ahead_on_the_loops_step_grid(monkeypatch):
    """MovingOrgan with the loop's step: the times n * step_s (as the loop counts them) are
    evaluated fifty at a time and pose the organ as one time alone does (within a few 1e-18 m:
    the array call's rounding); a time off the grid is evaluated alone, to the bit."""
    from surgisim.world import phantom
    from surgisim.world.phantom import MovingOrgan

    motion = make_motion(MotionConfig(Breathing(Rhythm(0.3)), Heartbeat(Rhythm(1.4)), seed=5))
    calls = []
    parts = phantom.mo.parts
    monkeypatch.setattr(phantom.mo, "parts", lambda m, t: calls.append(np.ndim(t)) or parts(m, t))
    ahead, alone = (MovingOrgan(None, np.eye(4), motion, 1.0, 1.0, step) for step in (0.002, 0.0))
    for n in range(1000, 1120):
        assert np.allclose(ahead.pose(n * 0.002), alone.pose(n * 0.002), rtol=0, atol=1e-15)
    assert calls.count(1) == 3 and calls.count(0) == 120        # 120 steps in three calls of 50; alone, one each
    assert np.array_equal(ahead.pose(2.0005), alone.pose(2.0005))

def test_drive_response_time_constant_and_acceleration_limit():
    from surgisim.kinematics.joints import respond

    for dt, tau in ((0.001, 0.02), (0.002, 0.004)):   # fine and coarse steps (heart_tracking's drives)
        qdot, trace = np.zeros(1), []
        for _ in range(200):
            qdot, _ = respond(qdot, np.ones(1), dt, tau, np.full(1, np.inf))
            trace.append(qdot[0])
        assert trace[round(tau / dt) - 1] == pytest.approx(1 - np.exp(-1), abs=0.01)   # 63% at one time constant
    qdot, mean = respond(np.zeros(1), np.ones(1), dt, 0.0, np.full(1, 50.0))
    assert qdot[0] == pytest.approx(50.0 * dt) and mean[0] == pytest.approx(25.0 * dt)   # acceleration capped: a ramp
    assert respond(np.zeros(1), np.ones(1), dt, 0.0, np.full(1, np.inf)) == (1.0, 1.0)  # ideal drive


def test_a_lagged_drive_moves_the_same_whatever_its_step():
    """A 20 ms lag driven by a step of 1 rad/s for 0.08 s, then held at 0: stepped at 0.5, 4 and
    40 ms (the breathing task's physics step and control period), the joint lies where the
    continuous solution puts it, t - tau (1 - exp(-t / tau)), to 1e-12, at every 40 ms."""
    from surgisim.kinematics.joints import respond

    tau, limit = 0.02, np.full(1, np.inf)
    exact = {}
    for dt in (0.0005, 0.004, 0.04):
        q, qdot, out = 0.0, np.zeros(1), []
        for k in range(round(0.2 / dt)):
            qdot, mean = respond(qdot, np.ones(1) if (k + 0.5) * dt < 0.08 else np.zeros(1), dt, tau, limit)
            q += mean[0] * dt
            if round((k + 1) * dt / 0.04, 9).is_integer():
                out.append(q)
        exact[dt] = np.array(out)
    t = np.arange(1, 6) * 0.04
    on = np.minimum(t, 0.08)
    off = np.maximum(t - 0.08, 0.0)
    continuous = on - tau * (1 - np.exp(-on / tau)) + (1 - np.exp(-0.08 / tau)) * tau * (1 - np.exp(-off / tau))
    for trace in exact.values():
        np.testing.assert_allclose(trace, continuous, atol=1e-12, rtol=0)


def test_a_scenario_replays_a_recorded_profile():
    """[motion] profile: the CSV replayed on top of the synthetic breathing; a missing file is a one-line error."""
    from surgisim.scenario import load
    from surgisim.world.phantom import motion_from_section

    plain = motion_from_section(load("breathing_laparoscope").motion, 0, 30.0)
    sc = load("breathing_laparoscope", ("motion.profile='phantoms/breathing_profile.csv'",))
    m = motion_from_section(sc.motion, 0, 30.0)
    prof = load_profile(PROFILE)
    added = parts(m, prof.t[:-1]).translation - parts(plain, prof.t[:-1]).translation
    assert np.max(np.abs(added - prof.translation[:-1])) < 1e-15
    with pytest.raises(ScenarioError, match="motion.profile: file not found") as info:
        load("breathing_laparoscope", ("motion.profile='no_such.csv'",))
    assert "\n" not in str(info.value)
