"""Uncalibrated reach: the laparoscope brings the laser spot to an image goal with no kinematic
and no camera model (eye-in-hand; seed 000, uncalibrated visual servoing with Broyden updates).

The world, the camera and the spot detector are the centering task's. The controller
(control/uncalibrated_servo.py) moves trocar_pitch and trocar_yaw, identifies the spot's
Jacobian in those joints by test moves, then servoes point_to_point(spot, goal) updating it
with Broyden's rule. It gets no Jacobian, no intrinsics, no depth: only the image, the encoders
and the goal pixel (the image centre by default, known from the image size). A scenario may give a
starting Jacobian instead of the test moves (controller.jacobian_px_per_rad), e.g. a wrong one.
Metrics add the estimate's error against the true Jacobian (finite differences of the true
projection through the holder's model, ground truth) when servoing starts and at the end.
"""
from dataclasses import dataclass

import numpy as np

from surgisim import metrics
from surgisim.camera.acquisition import Frame
from surgisim.checks import check_loop
from surgisim.control.uncalibrated_servo import UncalibratedServo, params_from_section, starting_jacobian
from surgisim.errors import ScenarioError
from surgisim.fields import integer, num, vector
from surgisim.sections import Camera, Faults, Phantom, Robot, Run, Task, Timing
from surgisim.specification import Alignment, TaskPrimitive
from surgisim.tasks.centering import Centering, Laser, Vision


# --- the scenario's tables, cross-key rules and metrics ------------------------------------
@dataclass(frozen=True)
class UncalibratedController(Timing):
    """Uncalibrated servoing (control/uncalibrated_servo.py): test moves, then Broyden updates."""

    gain: float = num(2.0, lo=0.0, lo_open=True)               # 1/s
    probe_rad: float = num(0.01, lo=0.0, lo_open=True)         # first test move of each joint
    max_rate: float = num(0.3, lo=0.0, lo_open=True)           # rad/s
    approach_s: float = num(0.06, lo=0.0, lo_open=True)        # drive to a test position
    arrive_tol: float = num(0.01, lo=0.0, lo_open=True)        # fraction of the test move
    broyden_alpha: float = num(0.5, lo=0.0, lo_open=True, hi=1.0)
    min_step_rad: float = num(0.002, lo=0.0)                   # shortest move Broyden learns from
    jacobian_px_per_rad: tuple = vector([], n=4)               # [J11, J12, J21, J22] to start from; empty: test moves


@dataclass(frozen=True)
class ReachController(UncalibratedController):
    """The uncalibrated reach: the spot to desired_px, done within done_px for hold frames."""

    desired_px: tuple = vector([], n=2)                        # empty: the image centre
    done_px: float = num(0.3, lo=0.0, lo_open=True)
    hold: int = integer(5, lo=1)


def check_uncalibrated(where: str, s) -> None:
    J = s.controller.jacobian_px_per_rad
    if J and abs(np.linalg.det(np.reshape(J, (2, 2)))) < 1e-9 * max(np.abs(J)) ** 2:
        raise ScenarioError(f"{where}: controller.jacobian_px_per_rad: expected an invertible 2x2 matrix "
                            f"[J11, J12, J21, J22], got {list(J)}")


#: The metrics a run reports (the names [expect] may use), in print order.
METRICS = ("initial_error_px", "final_error_px", "final_measured_error_px", "settling_time_s",
           "identification_time_s", "final_stage", "broyden_updates", "jacobian_error_initial",
           "jacobian_error_final", "detection_error_max_px", "max_overshoot_ratio") + metrics.COMMON

INPUTS = (0, 1)   # trocar_pitch, trocar_yaw


class UncalibratedReach(Centering):
    def make_controller(self) -> UncalibratedServo:
        sc = self.scenario
        ctl = sc.controller
        self.desired_px = np.array(ctl.desired_px or ((sc.camera.width - 1) / 2, (sc.camera.height - 1) / 2))
        reach = TaskPrimitive(goal=(Alignment("point_to_point", ("spot", "goal")),), done=ctl.done_px, hold=ctl.hold)
        params = params_from_section(ctl, INPUTS, "spot")
        self.jacobian_truth: dict[str, float] = {}
        return UncalibratedServo(params, (reach,), len(self.plant.q), starting_jacobian(ctl), {"goal": self.desired_px})

    def process(self, frame: Frame) -> None:
        ctl = self.controller
        if ctl.J is not None and "initial" not in self.jacobian_truth:  # the estimate servoing starts from
            self.jacobian_truth["initial"] = self.jacobian_error(ctl.J, frame.encoders)
        super().process(frame)

    def true_jacobian(self, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
        """d(spot pixel)/d(inputs) at joints q, by central differences of the true projection (truth)."""
        P = self.laser.spot.point
        columns = []
        for i in INPUTS:
            dq = np.zeros(len(q))
            dq[i] = h
            plus, minus = (self.intrinsics.project((np.linalg.inv(self.plant.holder.tool_pose(q + s * dq)) @ np.append(P, 1))[:3])
                           for s in (1.0, -1.0))
            columns.append((plus - minus) / (2 * h))
        return np.column_stack(columns)

    def jacobian_error(self, J: np.ndarray, q: np.ndarray) -> float:
        """Relative Frobenius error of an estimate against the true Jacobian at q."""
        J_true = self.true_jacobian(q)
        return float(np.linalg.norm(J - J_true) / np.linalg.norm(J_true))

    def task_metrics(self) -> dict:
        out = super().task_metrics()
        ctl = self.controller
        out.update(identification_time_s=ctl.identification_time, final_stage=ctl.stage,
                   broyden_updates=ctl.updates,
                   jacobian_error_initial=self.jacobian_truth.get("initial"),
                   jacobian_error_final=self.jacobian_error(ctl.J, self.plant.q) if ctl.J is not None else None)
        return out


TASK = Task("uncalibrated", {"robot": Robot, "camera": Camera, "phantom": Phantom, "laser": Laser, "vision": Vision,
                           "controller": ReachController, "run": Run, "faults": Faults}, METRICS, UncalibratedReach,
            "surgisim.viz.centering:CenteringRecorder", checks=(check_loop, check_uncalibrated))
