"""Faults a real loop sees, injected where they happen (the [faults] table, sections.Faults).

The loop (runner.Loop) asks the injector at each place a fault can strike:
  frames    as a frame is delivered: dropped (it never reaches vision: a 500 Hz camera loses
            frames, a bus transfer stalls), frozen (the previous frame's image again, stamped as
            new: a driver handing back a stale buffer), glare (a saturated disc: a specular flash
            off wet tissue or an instrument) or a noise burst (electrical interference);
  encoders  as they are read (latched at an exposure, or at a control step): one joint's reading
            off by a spike (a glitch of the encoder's counter or its bus);
  drives    as the plant advances: stalled or slowed (a drive in fault, a cable caught);
  lights    as a frame is exposed: the task's emitters (laser, LEDs) off;
  control   as a command is queued: the control step overran, its command arrives late.
Each kind happens at a rate (drawn from the run's seed in a stream of its own: a run whose rates
are 0 draws nothing and gives the results of a run without the table) and in scheduled intervals.
Each occurrence is counted for the metrics and told to the observers (a recorder logs it as a
warning in its events).
"""
import dataclasses

import cv2
import numpy as np

#: The stream of the run's seed the faults draw from (apart from the sensor noise's).
STREAM = 0xFA17


def within(t: float, intervals) -> bool:
    """Whether time t (s) lies in one of the [start_s, duration_s) intervals (to 1 ns: a step's
    time n dt and start + duration are sums rounded differently)."""
    return any(start - 1e-9 <= t < start + duration - 1e-9 for start, duration in intervals)


class FaultInjector:
    """The faults of a [faults] table (sections.Faults) for a run seeded `seed`; counts in
    self.counts (the FAULT_METRICS names), each occurrence passed to report(kind, text)."""

    def __init__(self, table, seed: int, report=None):
        self.table = table
        self.rng = np.random.default_rng((seed, STREAM))
        self.report = report or (lambda kind, text: None)
        self.counts = dict.fromkeys(("dropped_frames", "frozen_frames", "glare_frames", "noise_frames",
                                     "encoder_spikes", "lights_off_frames", "overrun_steps"), 0)
        self.stalled_s = 0.0
        self._previous_image = None

    def _strikes(self, kind: str, t: float) -> bool:
        """Whether a fault of this kind strikes now: in a scheduled interval, or by its rate."""
        rate = getattr(self.table, f"{kind}_rate")
        return within(t, getattr(self.table, f"{kind}_at")) or (rate > 0 and self.rng.random() < rate)

    def _count(self, name: str, kind: str, text: str) -> None:
        self.counts[name] += 1
        self.report(kind, text)

    # --- the places faults strike -------------------------------------------------------------
    def frame(self, frame):
        """The frame as vision receives it (a new Frame where a fault changed its image), or None:
        dropped. Frame faults are drawn in one order (drop, freeze, glare, noise) at the frame's
        exposure time."""
        t = frame.t
        if self._strikes("drop", t):
            self._count("dropped_frames", "drop", f"frame of t = {t:.4g} s dropped")
            return None
        image = frame.image
        if self._previous_image is not None and self._strikes("freeze", t):
            image = self._previous_image
            self._count("frozen_frames", "freeze", f"frame of t = {t:.4g} s frozen: the previous image again")
        if self._strikes("glare", t):
            image = self._glare(image)
            self._count("glare_frames", "glare", f"glare on the frame of t = {t:.4g} s")
        if self._strikes("noise", t):
            image = self._noise(image)
            self._count("noise_frames", "noise", f"noise burst on the frame of t = {t:.4g} s")
        self._previous_image = frame.image
        return frame if image is frame.image else dataclasses.replace(frame, image=image)

    def _glare(self, image: np.ndarray) -> np.ndarray:
        """A saturated (white) disc of glare_radius_px at a uniformly drawn pixel."""
        h, w = image.shape[:2]
        centre = (int(self.rng.integers(w)), int(self.rng.integers(h)))
        out = image.copy()
        cv2.circle(out, centre, int(round(self.table.glare_radius_px)), (255, 255, 255), -1, lineType=cv2.LINE_AA)
        return out

    def _noise(self, image: np.ndarray) -> np.ndarray:
        noise = self.rng.normal(0.0, self.table.noise_burst_std, image.shape[:2])
        return np.clip(image.astype(np.float32) + noise[..., None], 0, 255).astype(np.uint8)

    def encoders(self, q: np.ndarray, t: float) -> np.ndarray:
        """An encoder reading at time t: q, or q with one joint (drawn) off by encoder_spike."""
        if not self._strikes("encoder_spike", t):
            return q
        joint = int(self.rng.integers(len(q)))
        out = np.array(q, dtype=float)
        out[joint] += self.table.encoder_spike
        self._count("encoder_spikes", "encoder_spike", f"encoder {joint} reads {self.table.encoder_spike:+g} off "
                                                       f"at t = {t:.4g} s")
        return out

    def drive_speed(self, t: float, dt: float) -> float:
        """The drives' speed over the step of dt s from t, as a fraction of their response
        (the plant's drive_speed): stall_speed while stalled, else 1."""
        if not within(t, self.table.stall_at):
            return 1.0
        if not within(t - dt, self.table.stall_at):
            self.report("stall", f"drives at {self.table.stall_speed:g} of their speed from t = {t:.4g} s")
        self.stalled_s += dt
        return self.table.stall_speed

    def lights_on(self, t: float) -> bool:
        """Whether the task's emitters light the exposure starting at t."""
        if within(t, self.table.lights_off_at):
            self._count("lights_off_frames", "lights_off", f"lights off for the exposure at t = {t:.4g} s")
            return False
        return True

    def overrun_s(self, t: float) -> float:
        """How late (s) the command of the control step at t arrives beyond its compute delay."""
        if not self._strikes("overrun", t):
            return 0.0
        self._count("overrun_steps", "overrun", f"control step at t = {t:.4g} s overran by {self.table.overrun_s:g} s")
        return self.table.overrun_s

    def metrics(self) -> dict:
        return {**self.counts, "stalled_s": self.stalled_s}
