"""The prediction's trust (prediction/trust.py), on a 1.2 Hz sine sampled at 250 Hz with the
heart task's horizons (lead 6 ms, rounded to 2 samples: 8 ms; feedback's 6 ms + 1/30 s, 10
samples: 40 ms): a prediction is trusted once its
error is well below feedback's change over its horizon, only after a memory's worth of
comparisons, never when it is worse than holding, and the trust is withdrawn when it degrades."""
import numpy as np

from surgisim.prediction.trust import PredictionTrust

DT, LEAD, FEEDBACK, MEMORY = 1 / 250, 0.006, 0.006 + 1 / 30, 1 / 1.2
W = 2 * np.pi * 1.2


def motion(t: float) -> float:
    return 0.005 * np.sin(W * t)


def verdicts(predict, seconds: float = 6.0) -> np.ndarray:
    """trusted after each sample, for predict(t, h) the prediction said at t for t + h."""
    trust = PredictionTrust(1, LEAD, FEEDBACK, DT, MEMORY)
    out = []
    for k in range(int(seconds / DT)):
        t = k * DT
        trust.sample(0, t, motion(t), predict(t, trust.lead_s))
        out.append(trust.trusted)
    return np.array(out)


def test_an_exact_prediction_is_trusted_after_a_memory_of_comparisons():
    trusted = verdicts(lambda t, h: motion(t + h))
    first = np.argmax(trusted) * DT
    assert MEMORY <= first <= MEMORY + FEEDBACK + 2 * DT   # a cycle of checks, from feedback's horizon on
    assert trusted[int(first / DT):].all()


def test_a_prediction_worse_than_holding_is_never_trusted():
    """A quarter-period phase error: the prediction's error is 1.4x the motion's amplitude, far
    above feedback's change over 40 ms (0.3x)."""
    assert not verdicts(lambda t, h: motion(t + h + 0.25 / 1.2)).any()


def test_trust_is_withdrawn_when_the_prediction_degrades():
    """Exact until 3 s, then 60 ms late (about 1.5x feedback's change): withdrawn within a memory."""
    trusted = verdicts(lambda t, h: motion(t + h) if t < 3.0 else motion(t + h - 0.06))
    assert trusted[int(2.9 / DT)]
    assert not trusted[int((3.0 + LEAD + MEMORY) / DT):].any()
