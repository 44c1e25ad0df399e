"""Every interaction matrix against a finite-difference derivative of its feature under camera
motion: random poses, central differences, relative error < 1e-5 (issue: visual servoing toolkit)."""
import numpy as np
import pinocchio as pin
import pytest

from surgisim.camera.model import Intrinsics
from surgisim.features.line import interaction_line, line_from_points
from surgisim.features.point import interaction_normalized, interaction_pixel
from surgisim.features.point3d import interaction_log_depth, interaction_point3d, log_depth

EPS = 1e-6


def moved(cP: np.ndarray, twist: np.ndarray, h: float) -> np.ndarray:
    """A scene point's camera coordinates after the camera moves by twist [v; w] (camera frame)
    for h seconds: cP' = (cMc')^-1 cP with cMc' = exp(h twist)."""
    cMc = pin.exp6(pin.Motion(h * twist))
    return cMc.inverse().act(cP)


def numeric(feature, cP_points: list, twist: np.ndarray) -> np.ndarray:
    return (feature([moved(p, twist, EPS) for p in cP_points]) - feature([moved(p, twist, -EPS) for p in cP_points])) / (2 * EPS)


def check(feature, L: np.ndarray, points: list, rng) -> None:
    worst = 0.0
    for _ in range(6):
        twist = rng.normal(size=6)
        expected = L @ twist
        got = numeric(feature, points, twist)
        worst = max(worst, np.linalg.norm(got - expected) / np.linalg.norm(expected))
    assert worst < 1e-5, worst


def random_point(rng) -> np.ndarray:
    return np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(0.4, 1.5)])


@pytest.mark.parametrize("seed", range(5))
def test_point_features(seed):
    rng = np.random.default_rng(seed)
    P = random_point(rng)
    x, y = P[:2] / P[2]
    check(lambda ps: ps[0][:2] / ps[0][2], interaction_normalized(x, y, P[2]), [P], rng)
    K = Intrinsics(300.0, 310.0, 160.0, 120.0, 320, 240)
    check(lambda ps: K.project(ps[0]), interaction_pixel(K.project(P), P[2], K), [P], rng)
    check(lambda ps: ps[0], interaction_point3d(P), [P], rng)
    check(lambda ps: np.array([log_depth(ps[0], 0.7)]), interaction_log_depth(P), [P], rng)


@pytest.mark.parametrize("seed", range(5))
def test_line_feature(seed):
    rng = np.random.default_rng(seed)
    P1, P2 = random_point(rng), random_point(rng)
    # A plane through the 3D line and a third point off it, not through the optical centre.
    P3 = random_point(rng)
    n = np.cross(P2 - P1, P3 - P1)
    plane = np.append(n, -n @ P1)

    def feature(ps):
        rho, theta = line_from_points(ps[0][:2] / ps[0][2], ps[1][:2] / ps[1][2])
        return np.array([rho, theta])

    rho, theta = feature([P1, P2])
    check(feature, interaction_line(rho, theta, plane), [P1, P2], rng)
