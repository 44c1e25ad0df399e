"""Generalized predictive control (control/gpc.py) on a loop of delay and lag: the law against a
target it knows ahead (the compensator's predicted disturbance, here exact), the plant run as
the drives do (a command acts D periods late, the rate follows it through a first-order lag)."""
from collections import deque
from dataclasses import replace

import numpy as np
import pytest

from surgisim.control.compensation import CompensationParams, Compensator
from surgisim.control.gpc import Gpc, GpcParams, matched_weight, step, step_response_time

PERIOD, DELAY, LAG = 0.002, 1, 0.004     # the heart loop's, as identified (docs/tasks/heart.md)
GAIN = 30.0                               # the heart's feedback gain, 1/s


def law(lag_s: float = LAG) -> GpcParams:
    p = GpcParams(PERIOD, DELAY, lag_s, DELAY + 40, 40, 0.0)
    return replace(p, weight=matched_weight(p, DELAY * PERIOD + lag_s + 1.0 / GAIN))


def follow(params: GpcParams, target, true_lag_s: float, seconds: float = 3.0, feedback: bool = False) -> float:
    """RMS of target - x over the last second, relative to the target's RMS there: the plant of
    delay DELAY and lag true_lag_s driven by the law (GPC knowing the target over its horizon, or
    feedback at GAIN on the current error)."""
    controller, plant = Gpc(params, 1), replace(params, lag_s=true_lag_s)
    x, r = np.zeros(1), np.zeros(1)
    pending = deque([np.zeros(1)] * DELAY)
    errors, values = [], []
    steps = round(seconds / PERIOD)
    for k in range(steps):
        t = k * PERIOD
        if feedback:
            u = GAIN * (target(t) - x)
        else:
            w = target(t + PERIOD * np.arange(params.horizon + 1))[:, None]
            controller.observe(w)
            u = controller.command(x, w, pending)
        pending.append(u)
        arriving = pending.popleft()
        controller.issued(arriving)
        x, r = step(plant, x, r, arriving)
        if k >= steps - round(1.0 / PERIOD):
            errors.append(target(t + PERIOD) - x[0])
            values.append(target(t + PERIOD))
    return float(np.sqrt(np.mean(np.square(errors)) / np.mean(np.square(values))))


def beat(t):
    """A 1.6 Hz beat with its 2nd-6th harmonics (up to 9.6 Hz), metres."""
    t = np.asarray(t, dtype=float)
    return sum(0.003 / k * np.sin(2 * np.pi * 1.6 * k * t + k) for k in range(1, 7))


def test_the_matched_weight_answers_a_step_at_the_feedbacks_time():
    p = law()
    assert step_response_time(p) == pytest.approx(DELAY * PERIOD + LAG + 1.0 / GAIN, abs=2 * PERIOD)


@pytest.mark.parametrize("true_lag_s", [LAG, 1.5 * LAG, 0.5 * LAG])
def test_gpc_follows_a_known_beat_that_feedback_trails(true_lag_s):
    """Its model's lag right or 50% off: GPC leaves a few per cent of a beat it knows ahead, where
    feedback at the same step-response time leaves most of it."""
    gpc = follow(law(), beat, true_lag_s)
    feedback = follow(law(), beat, true_lag_s, feedback=True)
    assert gpc < 0.15 and feedback > 0.35, (gpc, feedback)


class KnownBeat:
    """A predictor that knows the beat: predict(h) is the disturbance h after its last sample,
    less the first sample's (what the compensator's predictors are fed)."""

    def __init__(self, sample_s: float):
        self.sample_s, self.samples = sample_s, 0

    def update(self, sample: float) -> None:
        self.samples += 1

    def predict(self, h: float) -> float:
        return float(beat((self.samples - 1) * self.sample_s + h) - beat(0.0))

    def predict_series(self, first_s: float, step_s: float, n: int) -> np.ndarray:
        return np.array([self.predict(first_s + j * step_s) for j in range(n)])


class Trust:
    """The compensator's trust, set by the test."""

    def __init__(self, lead_s: float):
        self.lead_s, self.trusted = lead_s, True

    def sample(self, *args) -> None:
        pass


def test_gpc_takes_over_from_feedback_on_the_targets_rate_of_the_moment():
    """The compensator hands a beat to feedback's law for 0.2 s (the prediction distrusted) and
    back: GPC's first command after it stays within the commands of its steady following, and
    from 20 ms on the tip misses the target by little more than it does there (taking the
    target's rate from a difference across the hand-back, it kicked at 6x and missed by 4 mm)."""
    sample_s = 2 * PERIOD
    params = CompensationParams("gpc", GAIN, DELAY * PERIOD + LAG, np.zeros(1), PERIOD, DELAY, sample_s,
                                smoothing_s=LAG, gpc=law())
    compensator = Compensator(params, np.eye(1), np.zeros(1), [KnownBeat(sample_s)])
    compensator.trust = Trust(params.lead_s)
    x, r = np.zeros(1), np.zeros(1)
    pending = deque([np.zeros(1)] * DELAY)
    commands, misses = {}, {}
    for k in range(round(2.0 / PERIOD)):
        t = k * PERIOD
        if k % 2 == 0:                                   # a sample every other period: y = x + d
            compensator.measure(t, x, x + beat(t) - beat(0.0), (0,))
        compensator.trust.trusted = not 1.0 <= t < 1.2
        u = compensator.command(t, x)
        pending.append(u)
        x, r = step(params.gpc, x, r, pending.popleft())  # the drives as the law's model has them
        commands[k], misses[k] = abs(u[0]), abs(x[0] + beat(t + PERIOD) - beat(0.0))
    steady = range(round(0.5 / PERIOD), round(1.0 / PERIOD))
    back = round(1.2 / PERIOD)
    assert commands[back] < 1.2 * max(commands[k] for k in steady)
    assert max(misses[k] for k in range(back + 10, back + 60)) < 1.5 * max(misses[k] for k in steady)
