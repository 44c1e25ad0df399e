"""Image line feature (rho, theta) (Espiau, Chaumette & Rives 1992; ViSP's vpFeatureLine).

A 3D line is the intersection of planes; in the camera frame choose the plane
A X + B Y + C Z + D = 0 (D != 0) that contains it and not the optical centre. Its image, in
normalized coordinates, is x cos(theta) + y sin(theta) = rho. With
lambda_rho = (A rho cos(theta) + B rho sin(theta) + C) / D and
lambda_theta = (A sin(theta) - B cos(theta)) / D:
  L_rho   = [l_r cos(t), l_r sin(t), -l_r rho, (1 + rho^2) sin(t), -(1 + rho^2) cos(t), 0]
  L_theta = [l_t cos(t), l_t sin(t), -l_t rho, -rho cos(t), -rho sin(t), -1]
"""
import numpy as np


def line_from_points(p1: np.ndarray, p2: np.ndarray) -> tuple[float, float]:
    """(rho, theta) of the image line through two normalized points, theta in (-pi, pi]."""
    d = p2 - p1
    theta = np.arctan2(d[0], -d[1])      # the line's normal is (cos theta, sin theta)
    rho = p1[0] * np.cos(theta) + p1[1] * np.sin(theta)
    return float(rho), float(theta)


def interaction_line(rho: float, theta: float, plane: np.ndarray) -> np.ndarray:
    """2x6 interaction matrix of (rho, theta); plane = (A, B, C, D) in the camera frame."""
    A, B, C, D = plane
    c, s = np.cos(theta), np.sin(theta)
    l_r = (A * rho * c + B * rho * s + C) / D
    l_t = (A * s - B * c) / D
    return np.array([
        [l_r * c, l_r * s, -l_r * rho, (1 + rho * rho) * s, -(1 + rho * rho) * c, 0.0],
        [l_t * c, l_t * s, -l_t * rho, -rho * c, -rho * s, -1.0],
    ])
