"""Frame acquisition: sensor noise, the exposure's timestamp, and the latency between exposure
and delivery to vision.

A frame exposed at step n reaches vision at step n + latency_steps (exposure, readout and
transfer lumped together; seed 004 "typical dynamic visual loop"). Noise is Gaussian on every
pixel (grey levels, the same on the three channels, rounded), drawn by OpenCV's generator
reseeded for each frame from the simulation's own seeded generator: deterministic per
simulation, and four times cheaper than numpy's normal draw. Each frame carries the time the
camera stamped it with, the true exposure time plus a Gaussian jitter of timestamp_jitter_s (its
standard deviation, s; calibration.py): the controllers see the stamp, the metrics the true time.
"""
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Frame:
    """One acquired image, the joint encoders latched at its exposure (a measurement, as a
    hardware-triggered camera gives), and the ground truth at its exposure (for metrics only)."""

    step: int              # physics step of the exposure
    t: float               # its time, s (truth)
    stamp: float           # the time the camera stamped (s): what the controllers see
    image: np.ndarray      # (h, w, 3) uint8 RGB
    encoders: np.ndarray   # joint positions at the exposure (rad, m)
    truth: dict


class Acquisition:
    """Noise, then a delivery queue ordered by exposure time."""

    def __init__(self, latency_steps: int, noise_std: float, rng: np.random.Generator,
                 timestamp_jitter_s: float, stamp_rng: np.random.Generator):
        self.latency_steps = latency_steps
        self.noise_std = noise_std
        self.rng = rng
        self.timestamp_jitter_s = timestamp_jitter_s
        self.stamp_rng = stamp_rng   # its own stream: a jitter does not move the noise's draws
        self._queue: deque[Frame] = deque()
        self.latest: Frame | None = None   # the newest frame exposed (surgisim snapshot saves it)

    def expose(self, step: int, t: float, image: np.ndarray, encoders: np.ndarray, truth: dict) -> None:
        """Queue the image rendered at this physics step, time t (RGB uint8), with noise added."""
        if self.noise_std > 0:
            cv2.setRNGSeed(int(self.rng.integers(2**31)))
            noise = np.empty(image.shape[:2], np.int16)
            cv2.randn(noise, 0.0, self.noise_std)
            image = cv2.add(image, cv2.merge([noise] * 3), dtype=cv2.CV_8U)
        stamp = t + self.timestamp_jitter_s * self.stamp_rng.standard_normal() if self.timestamp_jitter_s > 0 else t
        self.latest = Frame(step, t, stamp, image, encoders, truth)
        self._queue.append(self.latest)

    def delivered(self, step: int):
        """Frames whose latency has elapsed by this step, oldest first."""
        while self._queue and self._queue[0].step + self.latency_steps <= step:
            yield self._queue.popleft()
