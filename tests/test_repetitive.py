"""The endoscope's control pieces alone: the breathing period from the autocorrelation, the
plug-in repetitive controller learning a periodic disturbance period by period, and the inverse
deadband taking up a backlash (issue: flexible endoscope)."""
import numpy as np
import pytest

from surgisim.control.backlash_inverse import BacklashInverse
from surgisim.control.repetitive import RepetitiveController
from surgisim.kinematics.transmission import Backlash
from surgisim.prediction.period import estimate_period

DT = 0.04   # 25 Hz


def breathing(t: np.ndarray, period: float) -> np.ndarray:
    """A cos^4 breathing waveform (pixels), 20 px peak to peak."""
    return 20.0 * np.cos(np.pi * t / period) ** 4


def test_period_from_the_autocorrelation_within_one_percent():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 12.0, DT)
    for period in (3.0, 3.7, 4.6):
        x = np.column_stack([breathing(t, period), 0.3 * breathing(t + 0.5, period)]) + rng.normal(0, 0.5, (len(t), 2))
        # the search range must leave out twice the period (its correlation is as high)
        assert estimate_period(x, DT, 2.0, 5.0) == pytest.approx(period, rel=0.01)
    assert estimate_period(rng.normal(size=(len(t), 2)), DT, 2.0, 5.0) is None   # no rhythm, no period


def test_plug_in_repetitive_control_learns_a_periodic_disturbance():
    """An integrating feedback loop (gain 2 /s, one sample of delay) fed e + u_rep: the error's RMS
    over each period falls period by period, to under a tenth of the first's by the sixth; the
    feedback alone keeps it."""
    period_s, gain = 3.2, 2.0
    n = round(period_s / DT)
    rms = {}
    for learning in (False, True):
        rep = RepetitiveController(gain=1.0, taps=5, lead=6, max_period=n + 5, channels=1)
        x, pending, errors = 0.0, 0.0, []
        for k in range(7 * n):
            e = breathing(np.array([k * DT]), period_s)[0] - 10.0 + x    # error: disturbance + robot
            u = rep.update(np.array([e]), n)[0] if learning else 0.0
            x, pending = x - gain * DT * pending, e + u                  # the command acts one sample late
            errors.append(e)
        rms[learning] = [np.sqrt(np.mean(np.square(errors[i * n:(i + 1) * n]))) for i in range(7)]
    assert all(b < a for a, b in zip(rms[True][1:], rms[True][2:]))
    assert rms[True][5] < 0.1 * rms[True][0]
    assert rms[False][6] > 0.8 * rms[False][1]


def test_inverse_deadband_takes_up_the_backlash():
    """A triangle motor command through a 0.1 rad deadband lags it by half the band after each
    reversal; through the inverse deadband first, the output follows the command."""
    b = 0.1
    t = np.arange(0.0, 8.0, DT)
    command = 0.3 * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * t / 4.0))
    plain, compensated = Backlash(b, 0.0), Backlash(b, 0.0)
    inverse = BacklashInverse(b, 1e-4, 0.0)
    lag_plain = np.array([plain(c) - c for c in command])
    lag_comp = np.array([compensated(inverse(c)) - c for c in command])
    settled = t > 1.0
    assert np.abs(lag_plain[settled]).max() == pytest.approx(b / 2, rel=1e-9)
    assert np.abs(lag_comp[settled]).max() < 0.1 * b
