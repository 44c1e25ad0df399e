"""The predictor a scenario asks for, for one row of a disturbance (control/compensation.py)."""
from dataclasses import replace

from surgisim.prediction import bands as physiology
from surgisim.prediction.baselines import LastSample, RepetitiveAt
from surgisim.prediction.harmonic import HarmonicPredictor, OscillatorBank, scaled

BREATHING_ALONE_HARMONICS = 5


def make_predictor(kind: str, dt: float, breathing_hz: float, heart_hz: float, units_per_metre: float,
                   rhythm: HarmonicPredictor | None = None,
                   defaults: OscillatorBank = OscillatorBank()):
    """One row's predictor, sampled every dt s: the harmonic bank on the components with a
    nominal rate (Hz, 0: absent), its trackers starting there, its noise scaled to the row's
    units (units_per_metre: pixels per metre of motion, 1 for metres); or a baseline: the
    repetitive predictor one nominal period back (the heart's if modelled), the last sample.
    rhythm: another row's harmonic predictor whose trackers this one shares; defaults: the bank's
    harmonics (breathing, heart) and noise densities, in metres. The fundamentals are tracked
    by autocorrelation (period.py)."""
    if kind == "last_sample":
        return LastSample()
    if kind == "repetitive":
        return RepetitiveAt(dt, 1.0 / (heart_hz or breathing_hz))
    bands, harmonics, stds = [], [], []
    # Without a heartbeat, breathing's 4th and 5th harmonics (about 1 Hz) are free to model its fast inhale.
    n_breathing = defaults.harmonics[0] if heart_hz > 0 else BREATHING_ALONE_HARMONICS
    for rate, band, n, std in ((breathing_hz, physiology.BREATHING, n_breathing, defaults.process_std[0]),
                               (heart_hz, physiology.HEART, defaults.harmonics[1], defaults.process_std[1])):
        if rate > 0:
            bands.append(replace(band, f0_hz=rate))
            harmonics.append(n)
            stds.append(std)
    bank = OscillatorBank(tuple(harmonics), tuple(stds), defaults.bias_std, defaults.noise_std, defaults.initial_std)
    bank = scaled(bank, units_per_metre)
    if rhythm is not None:
        return HarmonicPredictor(bank, tuple(bands), dt, rhythm.trackers, update_trackers=False)
    return HarmonicPredictor(bank, tuple(bands), dt)
