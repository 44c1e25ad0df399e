"""The prediction's trust (prediction/trust.py), on a 1.2 Hz sine sampled at 250 Hz with the
heart task's horizons (lead 6 ms, rounded to 2 samples: 8 ms; feedback's 6 ms + 1/30 s, 10
samples: 40 ms): a prediction is trusted once its
error is well below feedback's change over its horizon, only after a memory's worth of
comparisons, never when it is worse than holding, and the trust is withdrawn when it degrades;
a restart (a predictor's fit replaced) withdraws it until a new memory of comparisons."""
import numpy as np

from surgisim.prediction.trust import PredictionTrust

DT, LEAD, FEEDBACK, MEMORY = 1 / 250, 0.006, 0.006 + 1 / 30, 1 / 1.2
W = 2 * np.pi * 1.2


def motion(t: float) -> float:
    return 0.005 * np.sin(W * t)


def verdicts(predict, seconds: float = 6.0, restart: tuple | None = None) -> np.ndarray:
    """trusted after each sample, for predict(t, h) the prediction said at t for t + h; restart
    (time s, memory s): the record restarted before that time's sample."""
    trust = PredictionTrust(1, LEAD, FEEDBACK, DT, MEMORY)
    out = []
    for k in range(int(seconds / DT)):
        t = k * DT
        if restart is not None and k == int(restart[0] / DT):
            trust.restart(restart[1])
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


def test_a_restart_withdraws_the_trust_until_a_new_memory_of_comparisons():
    """An exact prediction, its record restarted at 3 s over a longer memory (a bank reopened at
    its first agreed rate, trusted anew over a period of that rate): untrusted from the restart,
    trusted again a new memory later, and the Compensator restarts it when its predictor's
    `reopened` count moves."""
    from surgisim.control.compensation import CompensationParams, Compensator

    longer = 2 * MEMORY
    trusted = verdicts(lambda t, h: motion(t + h), restart=(3.0, longer))
    assert trusted[int(2.99 / DT)] and not trusted[int(3.0 / DT)]
    again = np.argmax(trusted[int(3.0 / DT):]) * DT
    assert longer - DT <= again <= longer + 2 * DT

    class Exact:      # exact at the horizon, reopened at its 500th sample; its omegas (W / 2) set the new memory, 2 MEMORY
        omegas, reopened, n = np.array([W / 2]), 0, 0

        def update(self, sample):
            self.n += 1
            self.reopened = int(self.n >= 500)

        def predict(self, h):
            return motion(self.n * DT + h) - motion(DT)

    params = CompensationParams("predictive", 1 / (FEEDBACK - LEAD), LEAD, np.zeros(1), DT, 0, DT)
    compensator = Compensator(params, np.eye(1), np.zeros(1), [Exact()])
    seen = []
    for k in range(1, int(4.0 / DT)):
        compensator.measure(k * DT, np.zeros(1), np.array([motion(k * DT)]), [0])
        seen.append(compensator.trust.trusted)
    assert seen[498] and not any(seen[499:499 + int(0.95 * 2 * MEMORY / DT)]) and seen[-1]
