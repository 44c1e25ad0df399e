"""The same math as ViSP's boost-your-servo tutorial gives the same iteration counts:
191 with lambda = 0.5, 91 with the adaptive gain (4, 0.4, 30) (tutorial-boost-vs)."""
import numpy as np
import pinocchio as pin
import pytest

from surgisim.control.free_camera import servo_points
from surgisim.control.gains import AdaptiveGain, ConstantGain

SQUARE = np.array([[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]])
cdMo = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.75]))
# ViSP's vpHomogeneousMatrix(tx, ty, tz, tux, tuy, tuz): translation and theta-u.
cMo = pin.SE3(pin.exp3(np.radians([10.0, -10.0, 50.0])), np.array([0.15, -0.1, 1.0]))


@pytest.mark.parametrize("gain, visp_iterations", [(ConstantGain(0.5), 191), (AdaptiveGain(4.0, 0.4, 30.0), 91)])
def test_iteration_counts_match_visp(gain, visp_iterations):
    result = servo_points(SQUARE, cMo, cdMo, gain)
    assert result.iterations is not None and abs(result.iterations - visp_iterations) <= 3, result.iterations


def test_constant_gain_decays_the_error_exponentially():
    """e_{k+1} = (1 - lambda dt) e_k to first order: the measured per-step ratio of |e|."""
    result = servo_points(SQUARE, cMo, cdMo, ConstantGain(0.5))
    norms = np.linalg.norm(result.errors, axis=1)
    ratio = np.exp(np.polyfit(np.arange(len(norms))[50:], np.log(norms[50:]), 1)[0])
    assert ratio == pytest.approx(1 - 0.5 * 0.04, abs=2e-3)
