"""The image Jacobian identified from an excitation (seed 003: the interaction gains identified
with the robot's model, before the compensation; Krupa's J_w by open-loop moves, tasks/krupa.py,
the same principle from two moves): with the organ still, each frame's feature y (px) and the
joints q as the encoders read them at its exposure satisfy y = J q + c around the working point,
fitted by least squares over the record (c the feature at q = 0, a free intercept). The fit is
refused (None) when the joints' excursions over the record do not span both directions by
MIN_SPAN_COUNTS encoder counts (the smaller principal spread of the centred q), or fewer frames
than 2 (inputs + 1) show the feature. Units: px, rad.
"""
import numpy as np

MIN_SPAN_COUNTS = 20.0


def fit_jacobian(q: np.ndarray, y: np.ndarray, resolution: np.ndarray) -> np.ndarray | None:
    """J (features, inputs) from q (n, inputs) and y (n, features; nan rows: the feature lost)."""
    q, y = np.asarray(q, dtype=float), np.asarray(y, dtype=float)
    seen = ~np.isnan(y).any(axis=1)
    q, y = q[seen], y[seen]
    if len(q) < 2 * (q.shape[1] + 1):
        return None
    centred = (q - q.mean(axis=0)) / np.asarray(resolution, dtype=float)
    if np.linalg.svd(centred, compute_uv=False).min() / np.sqrt(len(q)) < MIN_SPAN_COUNTS:
        return None
    theta = np.linalg.lstsq(np.column_stack([q, np.ones(len(q))]), y, rcond=None)[0]
    return theta[:-1].T
