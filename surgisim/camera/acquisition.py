"""Frame acquisition: sensor noise, the exposure's timestamp, and the latency between exposure
and delivery to vision.

A frame exposed at step n reaches vision at step n + latency_steps (exposure, readout and
transfer lumped together; seed 004 "typical dynamic visual loop"). Noise is Gaussian on every
pixel (grey levels, the same on the three channels, rounded), drawn by OpenCV's generator
reseeded for each frame from the simulation's own seeded generator: deterministic per
simulation, and four times cheaper than numpy's normal draw. Each frame carries the time the
camera stamped it with, the true exposure time plus a Gaussian jitter of timestamp_jitter_s (its
standard deviation, s; calibration.py): the controllers see the stamp, the metrics the true time.
A frame's image may come as a render in flight (a function that returns it, world/scene.py
start_render): the noise's seed is drawn at the exposure, the noise added when the frame is
delivered.
"""
from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class _Exposure:
    """A frame as exposed: its image without noise (or the function that returns it) and the
    noise's seed (None: no noise)."""

    step: int
    t: float
    stamp: float
    image: object
    seed: int | None
    encoders: np.ndarray
    truth: dict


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
    """A delivery queue ordered by exposure time; each frame's noise added as it is delivered."""

    def __init__(self, latency_steps: int, noise_std: float, rng: np.random.Generator,
                 timestamp_jitter_s: float, stamp_rng: np.random.Generator):
        self.latency_steps = latency_steps
        self.noise_std = noise_std
        self.rng = rng
        self.timestamp_jitter_s = timestamp_jitter_s
        self.stamp_rng = stamp_rng   # its own stream: a jitter does not move the noise's draws
        self._queue: deque[_Exposure] = deque()
        self._latest: _Exposure | None = None

    @property
    def latest(self) -> Frame | None:
        """The newest frame exposed (surgisim snapshot saves it)."""
        return None if self._latest is None else self._frame(self._latest)

    def expose(self, step: int, t: float, image, encoders: np.ndarray, truth: dict) -> None:
        """Queue the image exposed at this physics step, time t (RGB uint8, or a function that
        returns it), its noise's seed drawn now."""
        seed = int(self.rng.integers(2**31)) if self.noise_std > 0 else None
        stamp = t + self.timestamp_jitter_s * self.stamp_rng.standard_normal() if self.timestamp_jitter_s > 0 else t
        self._latest = _Exposure(step, t, stamp, image, seed, encoders, truth)
        self._queue.append(self._latest)

    def delivered(self, step: int):
        """Frames whose latency has elapsed by this step, oldest first."""
        while self._queue and self._queue[0].step + self.latency_steps <= step:
            yield self._frame(self._queue.popleft())

    def _frame(self, e: _Exposure) -> Frame:
        """The exposure's frame: its image read, the noise added."""
        image = e.image() if callable(e.image) else e.image
        if e.seed is not None:
            cv2.setRNGSeed(e.seed)
            noise = np.empty(image.shape[:2], np.int16)
            cv2.randn(noise, 0.0, self.noise_std)
            image = cv2.add(image, cv2.merge([noise] * 3), dtype=cv2.CV_8U)
        return Frame(e.step, e.t, e.stamp, image, e.encoders, e.truth)

