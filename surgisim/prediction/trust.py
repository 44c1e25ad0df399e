"""Whether a disturbance prediction is worth acting on: its recent error against what feedback
alone would leave (control/compensation.py's hand-back).

Per row i, every sample d_i(t) is compared with what each law would have acted on: the
predictor's d_hat_i(t | t - lead) said lead_s earlier (the predictive law cancels the disturbance
predicted at its lead), and the sample d_i(t - lead - 1 / gain) (feedback's residual is the
disturbance's change over its loop's delay and time constant 1 / gain). Their squared errors are
averaged exponentially over memory_s (one period of the fastest rhythm: a whole cycle), then
summed over the rows:
  E_pred = sum_i <(d_i(t) - d_hat_i(t | t - lead))^2>,   E_hold = sum_i <(d_i(t) - d_i(t - lead - 1/gain))^2>.
The prediction is trusted from when sqrt(E_pred / E_hold) < TRUST_BELOW, after memory_s of
comparisons, until it rises above DISTRUST_ABOVE (the gap keeps the law from chattering).
restart(memory_s): a predictor that replaced its fit (a bank reopened at its first agreed rate,
harmonic.py) starts the record anew, untrusted: the old fit's errors are not the new one's, and
the new one, fitted from its prior, earns trust over a whole period of the rate it now runs on
(the nominal rate's period, memory_s at first, can be half of it: 3.7 s for a 6.7 s breath). The
record is one for all rows, so it restarts whole, and the new memory stays for the rest of the
run (withdrawing trust over it too); the old fit's predictions still due within lead_s are
scored on it.
Horizons are whole numbers of samples (at least one). Units: the disturbance's own; seconds.
"""
from collections import deque

import numpy as np

TRUST_BELOW = 0.5      # RMS prediction error over feedback's RMS change, to start trusting ...
DISTRUST_ABOVE = 0.8   # ... and to stop


def memory_s(*rates_hz: float) -> float:
    """One period (s) of the fastest of the rates (Hz; 0: absent), the trust's memory: the nominal
    rates at first, the agreed one at a restart."""
    return 1.0 / max(*rates_hz, 1e-3)


class PredictionTrust:
    def __init__(self, rows: int, lead_s: float, feedback_s: float, sample_s: float, memory_s: float):
        """lead_s: the predictive law's horizon; feedback_s: feedback's (its lead + 1 / gain)."""
        def samples(h: float) -> int:
            return max(1, round(h / sample_s))
        self._lead, self._hold = samples(lead_s), samples(feedback_s)
        self.lead_s = self._lead * sample_s
        self._said = [deque() for _ in range(rows)]                      # (due sample, predicted)
        self._held = [deque(maxlen=self._hold) for _ in range(rows)]     # the last samples (sample, d)
        self._mean_square = np.zeros((2, rows))                          # prediction, hold
        self._compared = np.zeros(rows, dtype=int)
        self.sample_s = sample_s
        self.restart(memory_s)

    def restart(self, memory_s: float) -> None:
        """A record anew over memory_s (s), untrusted (module docstring); the samples due or held stay."""
        self._weight = min(1.0, self.sample_s / memory_s)
        self._needed = int(np.ceil(memory_s / self.sample_s))           # comparisons before a verdict
        self._mean_square[:] = 0.0
        self._compared[:] = 0
        self.trusted = False

    def sample(self, row: int, t: float, d: float, predicted: float) -> None:
        """Row's sample d at time t (s) and its prediction for t + lead_s."""
        k = round(t / self.sample_s)
        said, held = self._said[row], self._held[row]
        while said and said[0][0] < k:
            said.popleft()
        if said and said[0][0] == k and held and held[0][0] == k - self._hold:   # lost samples: unchecked
            errors = np.array([d - said.popleft()[1], d - held[0][1]])
            self._mean_square[:, row] += self._weight * (errors**2 - self._mean_square[:, row])
            self._compared[row] += 1
        said.append((k + self._lead, predicted))
        held.append((k, d))
        if self._compared.min() >= self._needed:
            e_pred, e_hold = self._mean_square.sum(axis=1)
            limit = DISTRUST_ABOVE if self.trusted else TRUST_BELOW
            self.trusted = bool(e_pred < limit**2 * e_hold)
