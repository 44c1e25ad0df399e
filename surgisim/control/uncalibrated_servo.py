"""Uncalibrated visual servoing of a holder's joints: no kinematic model, no camera model
(Jagersand; seed 000, "Achieving visual goals: Uncalibrated Visual Servoing").

The controller knows which joints it moves (inputs, by index), which image point they move (the
moving feature, a name), and the task: a serial sequence of visual alignments
(surgisim/specification). It sees delivered frames (the features the detector found, and the
joint encoders latched at the frame's exposure) and the encoders now.

  identify  test moves along each input (control/uncalibrated.py BasisMoves: a probe, then +-h
            scaled to 10-20 px of image motion): the joints are driven to each target
            position, and the first frame exposed there gives the reading. The central
            differences are the initial Jacobian J = dy/dx (2 x n).
  servo     at each frame, Broyden's rank-1 update with the encoder and image changes since the
            previous frame (moves shorter than min_step are skipped), then the sequence's
            command: for a residual E, x_dot = -gain (dE/dy J)^+ E (capped per input, direction
            kept: uvs_step), or a guarded move's velocity, or nothing (hold still: a point lost).
  A given starting Jacobian skips the test moves (Broyden then learns from the servo's moves).
  Once the sequence is done its last alignment stays regulated; if it fails the robot holds.
Output: joint rates (rad/s, m/s) for every joint, zero on those the controller does not use.
"""
from dataclasses import dataclass

import numpy as np

from surgisim.control.uncalibrated import BasisMoves, Broyden, uvs_step
from surgisim.specification import Command, Sequence, TaskPrimitive, evaluate

STAGES = ("identify", "servo", "done", "failed")


@dataclass(frozen=True)
class UncalibratedParams:
    inputs: tuple           # indices of the joints moved
    moving: str             # the image point those joints move
    probe: np.ndarray       # first test move of each input (rad or m)
    gain: float             # 1/s
    max_rate: np.ndarray    # per input, rad/s or m/s
    approach_s: float       # time constant of the drive to a test position, s
    arrive_tol: float       # a test position is reached within this fraction of its move
    alpha: float            # Broyden step factor, (0, 1]
    min_step: float         # shortest move Broyden learns from (input units)


def params_from_section(ctl, inputs: tuple, moving: str) -> UncalibratedParams:
    """The parameters from a scenario's uncalibrated [controller] (sections.UncalibratedController)."""
    n = len(inputs)
    return UncalibratedParams(inputs, moving, np.full(n, ctl.probe_rad), ctl.gain, np.full(n, ctl.max_rate),
                              ctl.approach_s, ctl.arrive_tol, ctl.broyden_alpha, ctl.min_step_rad)


def starting_jacobian(ctl) -> np.ndarray | None:
    """A [controller]'s given starting Jacobian (2 x 2), or None: identify it by test moves."""
    return np.reshape(ctl.jacobian_px_per_rad, (2, 2)) if ctl.jacobian_px_per_rad else None


class UncalibratedServo:
    def __init__(self, params: UncalibratedParams, stages, n_joints: int, J0: np.ndarray | None = None,
                 fixed: dict | None = None):
        """J0: a starting Jacobian (2 x n, px per input unit) instead of the test moves; fixed:
        points known without measuring them, {name: px} (a goal pixel)."""
        self.params = params
        self.fixed = dict(fixed or {})
        self.sequence = Sequence(stages)
        self.n_joints = n_joints
        self.stage = "identify" if J0 is None else "servo"
        self.stage_log: list[tuple[float, str]] = [(0.0, self.stage)]
        self.moves: BasisMoves | None = None
        self.estimate = None if J0 is None else Broyden(J0, params.alpha, params.min_step)
        self.identified_J: np.ndarray | None = None
        self.failure = ""
        self.updates = 0                        # Broyden updates applied
        primitives = [stage for stage in self.sequence.stages if isinstance(stage, TaskPrimitive)]
        self.final_goal = primitives[-1].goal if primitives else ()   # kept regulated once done
        self._lost = False                      # the moving point missing from the last frame
        self._previous: tuple | None = None     # (encoders, moving point) of the last frame used
        self._rates = np.zeros(len(params.inputs))

    @property
    def identification_time(self) -> float | None:
        """When the test moves ended (s); None without test moves or before they end."""
        if self.moves is None:
            return None
        return next((t for t, stage in self.stage_log if stage == "servo"), None)

    @property
    def J(self) -> np.ndarray | None:
        """The current estimate of d(moving point)/d(inputs), px per input unit."""
        return None if self.estimate is None else self.estimate.J

    def _switch(self, t: float, stage: str) -> None:
        self.stage = stage
        self.stage_log.append((t, stage))

    def measure(self, measurement) -> None:
        """A delivered frame's measurement (parts.Measurement: exposure time, encoders latched
        with it, {name: px or None}), with the fixed points."""
        self.frame(measurement.t, measurement.encoders, {**measurement.features, **self.fixed})

    def frame(self, t: float, encoders: np.ndarray, features: dict) -> None:
        """A delivered frame: exposure time t (s), encoders at the exposure, {name: px or None}."""
        x = encoders[list(self.params.inputs)]
        y = features.get(self.params.moving)
        self._lost = y is None
        if self.stage == "identify":
            self._identify(t, x, y)
        elif self.stage in ("servo", "done"):
            self._servo(t, x, y, features)

    def _identify(self, t: float, x: np.ndarray, y: np.ndarray | None) -> None:
        p = self.params
        if y is None:
            return
        if self.moves is None:
            self.moves = BasisMoves(x, y, p.probe)
            return
        target = self.moves.target()
        if np.all(np.abs(x - target) <= p.arrive_tol * np.abs(target - self.moves.x0).max()):
            self.moves.observe(x, y)
            if self.moves.done:
                self.identified_J = self.moves.jacobian
                if self.identified_J is None:   # the point did not move with the inputs
                    self.failure = "identify: the test moves did not move the image point"
                    self._switch(t, "failed")
                    return
                self.estimate = Broyden(self.identified_J, p.alpha, p.min_step)
                self._previous = (x, y)
                self._switch(t, "servo")

    def _servo(self, t: float, x: np.ndarray, y: np.ndarray | None, features: dict) -> None:
        p = self.params
        if y is not None and self._previous is not None:
            self.updates += self.estimate.update(x - self._previous[0], y - self._previous[1])
        if y is not None:
            self._previous = (x, y)
        if self.sequence.status == "running":
            command = self.sequence.update(t, features)
            if self.sequence.status == "done":
                self._switch(t, "done")
            elif self.sequence.status == "failed":
                self._switch(t, "failed")
        if self.sequence.status == "done":
            command = Command(residual=evaluate(self.final_goal, features)) if self.final_goal else Command()
        elif self.sequence.status == "failed":
            command = Command()
        if command.residual is not None:
            J_E = command.residual.chain({p.moving: self.estimate.J})
            self._rates = uvs_step(command.residual.error, J_E, p.gain, p.max_rate)
        elif command.velocity is not None:
            self._rates = np.asarray(command.velocity, dtype=float)
        else:
            self._rates = np.zeros(len(p.inputs))

    def command(self, t: float, measurement, q: np.ndarray) -> np.ndarray:
        """Joint rates now, from the encoders q (the drive to a test position) or the last frame
        (given to measure())."""
        p = self.params
        rates = self._rates
        if self.stage == "identify":
            rates = np.zeros(len(p.inputs))
            target = self.moves.target() if self.moves is not None else None
            if target is not None and not self._lost:   # hold still while the point is out of sight
                rates = (target - q[list(p.inputs)]) / p.approach_s
                ratio = float(np.max(np.abs(rates) / p.max_rate))
                rates = rates / ratio if ratio > 1.0 else rates
        out = np.zeros(self.n_joints)
        out[list(p.inputs)] = rates
        return out
