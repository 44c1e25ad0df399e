"""The loop's delay and the drives' lag identified from the commands and the encoders
(identification/drives.py): a drive simulated as the plants' (kinematics/joints.py's first-order
lag, or kinematics/axes.py's velocity loop behind computed torque) behind a compute delay, then
identified; the heart task's own identification is checked in tests/test_heart.py."""
import numpy as np
import pytest

from surgisim.identification import linear
from surgisim.identification.drives import identify
from surgisim.kinematics.axes import AxisModel, VelocityLoop
from surgisim.kinematics.joints import Lag

PERIOD = 0.002


def drive(commands: np.ndarray, delay: int, tau: float, resolution: float = 0.0, axes=None) -> np.ndarray:
    """Encoders read at each control step of drives commanded so (the loop's order: read, command,
    the command reaches the drive after `delay` periods, the drive advances one period); quantised
    to `resolution` (0: exact). axes: the drives (respond() as joints.Lag's), by default a lag of
    tau with a 50 units/s^2 acceleration limit."""
    axes = axes or Lag(tau, np.full(commands.shape[1], 50.0))
    q, qdot, pending = np.zeros(commands.shape[1]), np.zeros(commands.shape[1]), []
    applied, encoders = np.zeros(commands.shape[1]), []
    for k, u in enumerate(commands):
        encoders.append(np.round(q / resolution) * resolution if resolution else q.copy())
        pending.append((k + delay, u))
        while pending and pending[0][0] <= k:
            applied = pending.pop(0)[1]
        qdot, mean = axes.respond(qdot, applied, PERIOD)
        q = q + mean * PERIOD
    return np.array(encoders)


def steps(n: int, axes: int, seed: int) -> np.ndarray:
    """Piecewise-constant rates of +-0.05 units/s, 20 periods each (as Krupa's identification moves)."""
    rng = np.random.default_rng(seed)
    return np.repeat(rng.choice([-0.05, 0.05], (n // 20, axes)), 20, axis=0)


@pytest.mark.parametrize("delay, tau", [(0, 0.004), (1, 0.004), (2, 0.004), (1, 0.0015), (3, 0.02)])
def test_the_delay_and_the_lag_are_identified(delay, tau):
    u = steps(600, 3, seed=delay)
    model = identify(u, drive(u, delay, tau), PERIOD)
    assert model.delay_s == pytest.approx(delay * PERIOD, abs=1e-12)
    assert model.time_constant_s == pytest.approx(tau, rel=0.01)
    assert model.fit_percent > 99 and model.axes == (0, 1, 2)


def test_quantised_encoders_leave_the_lag_unbiased():
    """A 19-bit encoder's 12 microradian step makes the rate noisy (6 mrad/s per count at 500 Hz,
    against 0.05 rad/s commands): the output-error fit stays within 5% of the lag, and the fit on
    the positions still reads the model as right."""
    u = steps(750, 2, seed=7)
    model = identify(u, drive(u, 1, 0.004, resolution=2 * np.pi / 2**19), PERIOD)
    assert model.delay_s == pytest.approx(PERIOD, abs=1e-12)
    assert model.time_constant_s == pytest.approx(0.004, rel=0.05)
    assert model.fit_percent > 99


def test_the_model_predicts_fresh_data():
    """Fitted to the first two thirds of a record, the model's output over the last third,
    simulated from its commands alone, fits the encoders there (the validation): 99.6% for the
    drive it models, read to a count; 60% for a compute delay beyond its reach (8 periods)."""
    u = steps(750, 2, seed=3)
    assert identify(u, drive(u, 1, 0.004, resolution=2 * np.pi / 2**19), PERIOD).validation_percent > 99
    assert identify(u, drive(u, 8, 0.004), PERIOD).validation_percent < 90


def test_a_loop_the_model_cannot_hold_reads_as_a_poor_fit():
    """A compute delay of 8 periods, beyond the model's max_delay of 4: the fit says so (78% here,
    where the heart task trusts 90% and more), and the lag absorbs what it can."""
    u = steps(750, 2, seed=7)
    model = identify(u, drive(u, 8, 0.004), PERIOD)
    assert model.fit_percent < 90
    assert model.time_constant_s > 2 * 0.004


def test_an_unmoved_loop_gives_no_model():
    u = np.zeros((300, 4))
    assert identify(u, drive(u, 1, 0.004), PERIOD) is None



COUNT = 2 * np.pi / 2**19     # a 19-bit encoder's count, rad
VELOCITY_LOOP = AxisModel(250.0, 0.01, 1.3, 20.0, 0.0, np.full(2, np.inf))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_velocity_loops_poles_and_lead_are_identified(seed):
    """Axes behind computed torque (kinematics/axes.py): a PI velocity loop, K_p 250/s and T_i
    10 ms, the true inertia 1.3x the modelled one, viscous friction 20/s, behind one period of
    compute delay, read to a count, excited by a random binary rate. H(s)'s poles are
    -106 +- 89j /s and its mean lag 1.04 ms (the DC group delay, (r K_p + beta) T_i / (r K_p) - T_i).
    One lag fits it under 90%; the model of order chosen by MDL (linear.py) is second order,
    its poles within 4% of the true ones (0.4-1.6% measured) and its lead within 5% of 2 + 1.04
    ms (0.1-2.8% off), and it predicts fresh data (validation 97.1-98.1%)."""
    r = 1 / VELOCITY_LOOP.inertia_ratio
    k = r * VELOCITY_LOOP.gain
    true = np.sort_complex(np.roots([1.0, k + VELOCITY_LOOP.viscous, k / VELOCITY_LOOP.integral_time_s]))
    u = np.random.default_rng(seed).choice([-0.05, 0.05], (500, 2))
    q = drive(u, 1, 0.0, resolution=COUNT, axes=VelocityLoop(VELOCITY_LOOP, 2))
    assert identify(u, q, PERIOD).fit_percent < 90
    model = linear.fit(u, q, PERIOD)
    assert model.order == 2 and model.d == 2
    for poles in model.poles():
        assert np.abs(np.sort_complex(poles) - true).max() < 0.04 * np.abs(true).max(), (poles, true)
    mean_lag = (k + VELOCITY_LOOP.viscous) * VELOCITY_LOOP.integral_time_s / k - VELOCITY_LOOP.integral_time_s
    np.testing.assert_allclose(model.lead_s(), PERIOD + mean_lag, rtol=0.05)
    fitted, validation = linear.scores(model, u, q)
    assert fitted > 98 and validation > 95
