"""Free-camera point servoing in closed form: the two tasks that need no rendering.

visp_four_points: ViSP's boost-your-servo tutorial (tutorial-boost-vs): 4 points, a free camera,
dt = 0.04 s, stop when the sum of squared errors < 1e-4; iterations with a constant gain, with
ViSP's adaptive gain, and with the best speed-capped gain (control/gains.py) whose caps are the
adaptive run's peak speeds, so it is faster without moving the camera faster.

discrete_delay: seed 004's discrete-time 2D loop (section 3.1.3, "Response of the discrete-time
2D VS with k = 0.34"): the same servo with L computed beforehand and the command acting one
frame late. For a per-frame gain k and a delay of d frames, each error mode follows
e[n+1] = e[n] - k e[n-d], z^(d+1) - z^d + k = 0, stable while k < 2 sin(pi / (2 (2d + 1)))
(k < 1 for d = 1; Astrom & Wittenmark, integrator with delay). The run measures the response at
k, its pole radius, and the stability limit by bisection on the measured growth rate.

The features are projected from the known points by the true camera: these tasks check control
laws against their published numbers, the way ViSP's simulations do, and say so.
"""
import math
import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from surgisim.control.free_camera import INTERACTIONS, PointsServoResult, servo_points
from surgisim.control.gains import AdaptiveGain, ConstantGain, SpeedCappedGain
from surgisim.control.law import SMOOTH_START_FORMS, SmoothStart
from surgisim.errors import ScenarioError
from surgisim.fields import choice, integer, num, rows, vector
from surgisim.metrics import max_overshoot_ratio
from surgisim.runner import reported
from surgisim.scenario import Scenario
from surgisim.sections import Task

# --- the scenario's tables, cross-key rules and metrics ------------------------------------
SQUARE_M = [[-0.1, -0.1, 0.0], [0.1, -0.1, 0.0], [0.1, 0.1, 0.0], [-0.1, 0.1, 0.0]]


@dataclass(frozen=True)
class PointTarget:
    """The points a free camera servoes on, in the object frame (m); ViSP's tutorial square."""

    points_m: tuple = rows(SQUARE_M, width=3)


@dataclass(frozen=True)
class ObjectPose:
    """The object's pose in the camera frame, cMo: translation (m) and theta-u rotation vector
    (degrees), as ViSP's vpHomogeneousMatrix(tx, ty, tz, tux, tuy, tuz); the object within 1 km of
    the camera (farther, its image is below a float's resolution)."""

    xyz_m: tuple = vector([0.0, 0.0, 0.75], n=3, lo=-1e3, hi=1e3)
    thetau_deg: tuple = vector([0.0, 0.0, 0.0], n=3, lo=-1e4, hi=1e4)


@dataclass(frozen=True)
class GainSchedules:
    """Closed-form point IBVS of a free camera (control/free_camera.py) under three gains: constant,
    ViSP's adaptive [lambda(0), lambda(inf), slope at 0], and the best of the speed-capped gains
    (control/gains.py SpeedCappedGain) with the caps the adaptive run reaches, over the candidate
    best_gain_max values (1/s; each at most 1 / period_s, past which the discrete error would
    change sign every step).

    ViSP parity (ViSP 3.5, vpServo + vpSimulatorCamera), for every run: interaction chooses L
    (current, desired, mean); pinv_rcond is the pseudo-inverse's relative singular-value cut-off
    (vpServo's 1e-6; 0 keeps every nonzero one); max_speed_mps (m/s) and max_rate_degps (deg/s,
    per component) saturate the camera twist as a whole as vpSimulatorCamera does (ViSP's 1 and
    90; 0: none); smooth_start_mu (1/s, 0: off) fades the initial command out, with
    smooth_start_form "initial" (minus the initial command) or "visp" (vpServo's formula, the
    initial term at the current gain; control/law.py SmoothStart)."""

    period_s: float = num(0.04, lo=0.0, lo_open=True)
    stop_sse: float = num(1e-4, lo=0.0, lo_open=True)
    max_iterations: int = integer(2000, lo=1)
    constant_gain: float = num(0.5, lo=0.0, lo_open=True)
    adaptive_gain: tuple = vector([4.0, 0.4, 30.0], n=3, lo=0.0)
    best_gain_max: tuple = vector([1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 20.0, 25.0], lo=0.0)
    interaction: str = choice("current", *INTERACTIONS)
    pinv_rcond: float = num(1e-6, lo=0.0, hi=1.0)
    max_speed_mps: float = num(0.0, lo=0.0)
    max_rate_degps: float = num(0.0, lo=0.0)
    smooth_start_mu: float = num(0.0, lo=0.0)
    smooth_start_form: str = choice("initial", *SMOOTH_START_FORMS)


@dataclass(frozen=True)
class DelayLoop:
    """Seed 004's discrete-time 2D loop (section 3.1.3): points IBVS with L computed beforehand at
    the goal, commands acting delay_frames sampling periods late; gain is the per-frame gain
    k = lambda period_s (dimensionless). The stability search runs limit_frames frames per trial
    from a start 1000 times closer to the goal (the linear regime)."""

    period_s: float = num(0.04, lo=0.0, lo_open=True)
    delay_frames: int = integer(1, lo=0, hi=20)
    gain: float = num(0.34, lo=0.0, lo_open=True)
    frames: int = integer(60, lo=2)
    limit_frames: int = integer(300, lo=20)


def check_points(where: str, s) -> None:
    """A free camera's point target: enough points, in front of the camera at the start and goal."""
    points = np.array(s.target.points_m)
    if len(points) < 3 or np.linalg.matrix_rank(points[1:] - points[0]) < 2:
        raise ScenarioError(f"{where}: target.points_m: expected at least 3 points not on one line, "
                            f"got {[list(p) for p in s.target.points_m]}")
    for key in ("start", "goal"):
        pose = s.sections[key]
        cP = points @ pin.exp3(np.radians(pose.thetau_deg)).T + pose.xyz_m
        if np.any(cP[:, 2] <= 0):
            raise ScenarioError(f"{where}: {key}.xyz_m: expected a pose with every target point in front of the "
                                f"camera (z > 0), got xyz_m {list(pose.xyz_m)}, thetau_deg {list(pose.thetau_deg)}")


def check_gains(where: str, s) -> None:
    servo = s.servo
    if not servo.best_gain_max:
        raise ScenarioError(f"{where}: servo.best_gain_max: expected at least one candidate gain, got []")
    too_high = [g for g in servo.best_gain_max if g * servo.period_s > 1.0]
    if too_high:
        raise ScenarioError(f"{where}: servo.best_gain_max: expected gains <= 1 / servo.period_s "
                            f"({1.0 / servo.period_s:g} 1/s), got {too_high[0]:g}")
    l0, linf, _ = servo.adaptive_gain
    if l0 < linf:
        raise ScenarioError(f"{where}: servo.adaptive_gain: expected [lambda(0), lambda(inf), slope] with "
                            f"lambda(0) >= lambda(inf), got {list(servo.adaptive_gain)}")


#: Closed-form free-camera tasks (no rendering, no holder).
VISP_FOUR_POINTS = ("iterations_constant", "iterations_adaptive", "iterations_best", "best_gain_max",
                    "peak_speed_mps", "peak_rate_radps", "best_peak_speed_mps", "best_peak_rate_radps", "wall_time_s")
DISCRETE_DELAY = ("gain", "delay_frames", "overshoot_ratio", "settling_frames", "pole_radius", "pole_radius_analytic",
                  "stability_limit", "stability_limit_analytic", "stability_limit_error", "wall_time_s")

SETTLE_FRACTION = 0.02


def object_pose(section) -> pin.SE3:
    """cMo from a [start] / [goal] table (translation m, theta-u degrees)."""
    return pin.SE3(pin.exp3(np.radians(section.thetau_deg)), np.array(section.xyz_m))


def peak_speeds(result: PointsServoResult) -> tuple[float, float]:
    """Largest linear speed (m/s) and angular rate (rad/s) the camera was commanded."""
    v = result.velocities
    return float(np.linalg.norm(v[:, :3], axis=1).max()), float(np.linalg.norm(v[:, 3:], axis=1).max())


def delay_stability_limit(d: int) -> float:
    """Largest per-frame gain k for which z^(d+1) - z^d + k = 0 has every root inside the unit circle."""
    return 2.0 * math.sin(math.pi / (2 * (2 * d + 1)))


def delay_pole_radius(k: float, d: int) -> float:
    """Largest root modulus of z^(d+1) - z^d + k (the slowest mode's decay per frame)."""
    return float(np.abs(np.roots([1.0, -1.0] + [0.0] * (d - 1) + [k] if d else [1.0, k - 1.0])).max())


class _FreePointsTask:
    """What the CLI and tests call: run() -> metrics, close(). Results stay in self.runs."""

    def __init__(self, scenario: Scenario, recorder=None):
        self.scenario = scenario
        self.oP = np.array(scenario.target.points_m)
        self.cMo, self.cdMo = object_pose(scenario.start), object_pose(scenario.goal)
        self.recorder = recorder
        self.runs: dict[str, PointsServoResult] = {}

    def run(self, duration: float | None = None, progress=None, stop=None) -> dict:
        """The metrics (in closed form, at once: there is no step to stop at)."""
        start = time.perf_counter()
        out = self.compute(progress)
        out["wall_time_s"] = time.perf_counter() - start
        if self.recorder is not None:
            self.recorder.log(self)
        return reported(out, self.scenario.metrics)

    def close(self) -> None:
        pass


class VispFourPoints(_FreePointsTask):
    def servo(self, gain) -> PointsServoResult:
        s = self.scenario.servo
        smooth = SmoothStart(s.smooth_start_mu, s.smooth_start_form) if s.smooth_start_mu > 0 else None
        return servo_points(self.oP, self.cMo, self.cdMo, gain, s.period_s, s.stop_sse, s.max_iterations,
                            interaction=s.interaction, smooth_start=smooth, rcond=s.pinv_rcond,
                            max_speed=s.max_speed_mps, max_rate=math.radians(s.max_rate_degps))

    def compute(self, progress) -> dict:
        s = self.scenario.servo
        self.period = s.period_s
        self.runs["constant"] = self.servo(ConstantGain(s.constant_gain))
        self.runs["adaptive"] = adaptive = self.servo(AdaptiveGain(*s.adaptive_gain))
        out = {"iterations_constant": self.runs["constant"].iterations,
               "iterations_adaptive": adaptive.iterations}
        if adaptive.iterations is None:
            return out
        speed, rate = peak_speeds(adaptive)
        best = None
        for i, at_most in enumerate(s.best_gain_max):
            result = self.servo(SpeedCappedGain(at_most, speed, rate))
            if result.iterations is not None and (best is None or result.iterations < best[1].iterations):
                best = (at_most, result)
            if progress is not None:
                progress((i + 1) / len(s.best_gain_max))
        out.update(peak_speed_mps=speed, peak_rate_radps=rate)
        if best is not None:
            self.runs["best"] = best[1]
            best_speed, best_rate = peak_speeds(best[1])
            out.update(iterations_best=best[1].iterations, best_gain_max=best[0],
                       best_peak_speed_mps=best_speed, best_peak_rate_radps=best_rate)
        return out


class DiscreteDelay(_FreePointsTask):
    def servo(self, gain: float, cMo: pin.SE3, frames: int) -> PointsServoResult:
        loop = self.scenario.loop
        return servo_points(self.oP, cMo, self.cdMo, ConstantGain(gain / loop.period_s), loop.period_s,
                            stop_sse=0.0, max_iterations=frames, interaction="desired", delay=loop.delay_frames)

    def growth_rate(self, gain: float) -> float:
        """Measured log growth of |e| per frame (negative: stable), from a start 1000 times closer
        to the goal: a line fitted to log |e| over the trial's last two thirds, leaving out what has
        reached rounding noise (1e-9 of the start)."""
        loop = self.scenario.loop
        near = pin.exp6(1e-3 * pin.log6(self.cMo * self.cdMo.inverse())) * self.cdMo
        norms = np.linalg.norm(self.servo(gain, near, loop.limit_frames).errors, axis=1)
        last = np.flatnonzero(norms > 1e-9 * norms[0])[-1]
        keep = np.arange(min(len(norms) // 3, last // 2), last + 1)
        return float(np.polyfit(keep, np.log(norms[keep]), 1)[0])

    def compute(self, progress) -> dict:
        loop = self.scenario.loop
        d, k = loop.delay_frames, loop.gain
        self.period = loop.period_s
        self.runs["response"] = response = self.servo(k, self.cMo, loop.frames)
        norms = np.linalg.norm(response.errors, axis=1)
        outside = np.flatnonzero(norms > SETTLE_FRACTION * norms[0])
        analytic = delay_stability_limit(d)
        lo, hi = 0.5 * analytic, 1.5 * analytic
        for i in range(24):  # bisection on the sign of the measured growth rate
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.growth_rate(mid) < 0 else (lo, mid)
            if progress is not None:
                progress((i + 1) / 24)
        limit = 0.5 * (lo + hi)
        decay = -self.growth_rate(k) if k < analytic else -math.inf
        return {"gain": k, "delay_frames": d, "overshoot_ratio": max_overshoot_ratio(response.errors),
                "settling_frames": int(outside[-1] + 1) if len(outside) < len(norms) else None,
                "pole_radius": math.exp(-decay), "pole_radius_analytic": delay_pole_radius(k, d),
                "stability_limit": limit, "stability_limit_analytic": analytic,
                "stability_limit_error": abs(limit - analytic) / analytic}


TASKS = (Task("visp_four_points", {"target": PointTarget, "start": ObjectPose, "goal": ObjectPose, "servo": GainSchedules},
              VISP_FOUR_POINTS, VispFourPoints, "surgisim.viz.free_camera:FreeCameraRecorder",
              checks=(check_points, check_gains)),
         Task("discrete_delay", {"target": PointTarget, "start": ObjectPose, "goal": ObjectPose, "loop": DelayLoop},
              DISCRETE_DELAY, DiscreteDelay, "surgisim.viz.free_camera:FreeCameraRecorder", checks=(check_points,)))
