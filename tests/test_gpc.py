"""Generalized predictive control (control/gpc.py) on a loop of delay and lag: the law against a
target it knows ahead (the compensator's predicted disturbance, here exact), the plant run as
the drives do (a command acts D periods late, the rate follows it through a first-order lag)."""
from collections import deque
from dataclasses import replace

import numpy as np
import pytest

from surgisim.control.gpc import Gpc, GpcParams, matched_weight, step_response_time

PERIOD, DELAY, LAG = 0.002, 1, 0.004     # the heart loop's, as identified (docs/tasks/heart.md)
GAIN = 30.0                               # the heart's feedback gain, 1/s


def law(lag_s: float = LAG) -> GpcParams:
    p = GpcParams(PERIOD, DELAY, lag_s, DELAY + 40, 40, 0.0)
    return replace(p, weight=matched_weight(p, DELAY * PERIOD + lag_s + 1.0 / GAIN))


def follow(params: GpcParams, target, true_lag_s: float, seconds: float = 3.0, feedback: bool = False) -> float:
    """RMS of target - x over the last second, relative to the target's RMS there: the plant of
    delay DELAY and lag true_lag_s driven by the law (GPC knowing the target over its horizon, or
    feedback at GAIN on the current error)."""
    controller = Gpc(params, 1)
    a = np.exp(-PERIOD / true_lag_s)
    c = true_lag_s * (1 - a) / PERIOD
    x, r = np.zeros(1), np.zeros(1)
    pending = deque([np.zeros(1)] * DELAY)
    errors, values = [], []
    steps = round(seconds / PERIOD)
    for k in range(steps):
        t = k * PERIOD
        if feedback:
            u = GAIN * (target(t) - x)
        else:
            u = controller.command(x, target(t + PERIOD * np.arange(params.horizon + 1))[:, None])
        controller.issued(u)
        pending.append(u)
        arriving = pending.popleft()
        x, r = x + PERIOD * ((1 - c) * arriving + c * r), a * r + (1 - a) * arriving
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
