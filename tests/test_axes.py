"""The manipulator's axes behind computed torque (kinematics/axes.py, seed 004's "Manipulator
model"): the ideal axes are joints.respond's lag; a PI velocity loop with the inertia off its
model and viscous friction follows H(s)'s step response; Coulomb friction holds a joint at rest
against a small command and takes its share of a larger one."""
import numpy as np
import pytest
from scipy import signal

from surgisim.kinematics.axes import AxisModel, VelocityLoop
from surgisim.kinematics.joints import respond

DT = 0.002


def run(loop: VelocityLoop, commands) -> tuple[np.ndarray, np.ndarray]:
    """(end rates, mean rates) per DT step, from rest."""
    v, ends, means = np.zeros(1), [], []
    for u in commands:
        v, mean = loop.respond(v, np.array([u]), DT)
        ends.append(v[0])
        means.append(mean[0])
    return np.array(ends), np.array(means)


def test_ideal_axes_are_the_first_order_lag():
    """K_p = 1 / tau, the inertia as modelled, no friction, no integral: the lag's exact solution
    (end and mean rates, joints.respond) within 4e-4, the largest change of command being 2
    (Heun's method on 0.1 ms sub-steps: 1.2e-4 measured there)."""
    commands = np.repeat([1.0, -0.5, 0.0, 2.0, 0.83], 25)
    ends, means = run(VelocityLoop(AxisModel(250.0, 0.0, 1.0, 0.0, 0.0, np.full(1, np.inf)), 1), commands)
    v, exact_ends, exact_means = np.zeros(1), [], []
    for u in commands:
        v, mean = respond(v, np.array([u]), DT, 0.004, np.full(1, np.inf))
        exact_ends.append(v[0])
        exact_means.append(mean[0])
    np.testing.assert_allclose(ends, exact_ends, atol=4e-4)
    np.testing.assert_allclose(means, exact_means, atol=4e-4)


def test_the_acceleration_limit_clips_the_loop():
    """The same loop with its acceleration limited to 50 units/s^2, a step of 2 from rest: a ramp
    at the limit until the lag's own deceleration is under it (t1 = (2 - 50 / K_p) / 50 = 36
    ms), then the lag, v = 2 - (50 / K_p) exp(-K_p (t - t1)): within 4e-4 at every step.
    (joints.respond ramps a whole step or none, so it is not this curve near t1.)"""
    ends, _ = run(VelocityLoop(AxisModel(250.0, 0.0, 1.0, 0.0, 0.0, np.full(1, 50.0)), 1), np.full(40, 2.0))
    t = DT * np.arange(1, 41)
    t1 = (2.0 - 50.0 / 250.0) / 50.0
    expected = np.where(t < t1, 50.0 * t, 2.0 - 0.2 * np.exp(-250.0 * (t - t1)))
    np.testing.assert_allclose(ends, expected, atol=4e-4)


def test_a_pi_velocity_loop_follows_its_transfer_function():
    """K_p 250/s, T_i 10 ms, the true inertia 1.3x the modelled one, viscous friction 20/s: the
    unit step's rate against H(s)'s step response (scipy.signal), within 0.2% of the step, and it
    overshoots (the pair of poles is underdamped: -106 +- 89j /s)."""
    model = AxisModel(250.0, 0.01, 1.3, 20.0, 0.0, np.full(1, np.inf))
    ends, _ = run(VelocityLoop(model, 1), np.ones(60))
    r = 1 / 1.3
    t = DT * np.arange(61)
    _, expected = signal.step(([r * 250.0, r * 250.0 / 0.01], [1.0, r * 250.0 + 20.0, r * 250.0 / 0.01]), T=t)
    assert np.abs(ends - expected[1:]).max() < 2e-3
    assert ends.max() > 1.05 and abs(ends[-1] - 1.0) < 0.01


@pytest.mark.parametrize("command, expected", [(0.01, 0.0), (0.1, 0.1 - 5.0 / 250.0)])
def test_coulomb_friction_holds_small_commands_and_takes_its_share_of_larger_ones(command, expected):
    """P alone (K_p 250/s), Coulomb friction 5 units/s^2: a command whose drive (K_p u = 2.5) is
    under the friction leaves the joint at rest; a larger one settles at u - gamma / K_p."""
    ends, means = run(VelocityLoop(AxisModel(250.0, 0.0, 1.0, 0.0, 5.0, np.full(1, np.inf)), 1), np.full(100, command))
    assert ends[-1] == pytest.approx(expected, abs=1e-6)
    if expected == 0.0:
        np.testing.assert_array_equal(means, 0.0)
