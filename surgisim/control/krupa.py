"""Autonomous retrieval and positioning of Krupa's laser-pointing instrument (seed 003).

Stages, in order; each switches on a condition the scenario declares:
  identify  open-loop estimation of J_w ("Estimation of interaction matrix"): w_x* = const for
            dT, then w_y* = const for dT, the robot otherwise still; each column of J_w is the
            spot centre's image displacement over (w* dT). Skipped when J_w is given.
  retrieve  2D visual servo of the spot centre s_p to s_p* with (w_x, w_y) ("Control of the
            position of the spot"): s_p_dot = k (s_p* - s_p) = J_w w*, so w* = k J_w_hat^-1 (s_p* - s_p).
            Done when |s_p - s_p*| < retrieval_done_px for retrieval_done_hold_s.
  position  the same, plus the insertion rate v_z = k_d (D_hat - D*) regulating the cross-ratio
            depth D_hat to D*; the roll is left free. While the markers are not in view (no depth
            yet) the instrument advances along its shaft at approach_mps, for at most
            approach_max_m, to bring them into the field of view; then it holds. Once a depth
            has been measured, losing it holds the insertion.
Inputs are measurements only: (exposure time s, spot centre px) and (exposure time s, depth m).
Output: W_t = (w_x, w_y, w_z, v_z), rotation rates in the fixed trocar frame (rad/s) and the
insertion rate (m/s). A lost measurement gives zero for the rates it drives: the robot holds.
"""
from dataclasses import dataclass

import numpy as np

from surgisim.linalg import damped_pinv

STAGES = ("identify", "retrieve", "position")


@dataclass(frozen=True)
class KrupaParams:
    gain: float
    depth_gain: float
    desired_px: np.ndarray
    depth_target_m: float
    identify_rate: float
    identify_time_s: float
    identify_settle_s: float
    retrieval_done_px: float
    retrieval_done_hold_s: float
    approach_mps: float
    approach_max_m: float


@dataclass(frozen=True)
class Measurement:
    t: float          # exposure time of the frame it came from, s
    value: np.ndarray | float


class KrupaController:
    """The stage machine; call command() at the control rate."""

    def __init__(self, params: KrupaParams, jw_hat: np.ndarray | None = None):
        self.params = params
        self.jw_hat = jw_hat
        self.stage = "identify" if jw_hat is None else "retrieve"
        self.stage_log: list[tuple[float, str]] = [(0.0, self.stage)]
        self._columns: list[np.ndarray] = []
        self._move: dict | None = None       # the open-loop move in progress
        self._good_since: float | None = None
        self._settled_at = 0.0               # exposure time the robot was still after a move
        self._approached = 0.0               # blind insertion so far, m
        self._depth_seen = False             # once the depth was measured, never insert blind

    @property
    def moving_axis(self) -> int | None:
        """0 (w_x) or 1 (w_y) while an identification move is under way, else None."""
        return None if self._move is None else self._move["axis"]

    def _enter(self, t: float, stage: str) -> None:
        self.stage = stage
        self.stage_log.append((t, stage))

    def _identify(self, t: float, centre: Measurement | None) -> np.ndarray:
        p = self.params
        W = np.zeros(4)
        if self._move is None:  # wait for a frame exposed while still, then start the next move
            if centre is None or (self._columns and centre.t < self._settled_at):
                return W
            self._move = {"axis": len(self._columns), "start": t, "before": centre.value}
        m = self._move
        if t < m["start"] + p.identify_time_s - 1e-9:
            W[m["axis"]] = p.identify_rate
            return W
        m.setdefault("end", t)
        if centre is not None and centre.t >= m["end"] + p.identify_settle_s:
            self._columns.append((centre.value - m["before"]) / (p.identify_rate * p.identify_time_s))
            self._settled_at = centre.t
            self._move = None
            if len(self._columns) == 2:
                self.jw_hat = np.column_stack(self._columns)
                self._enter(t, "retrieve")
        return W

    def command(self, t: float, dt: float, centre: Measurement | None, depth: Measurement | None) -> np.ndarray:
        """W_t at time t (s) from the latest measurements (None when lost); dt: control period."""
        p = self.params
        if self.stage == "identify":
            return self._identify(t, centre)
        W = np.zeros(4)
        if centre is None:
            self._good_since = None
            return W
        e = centre.value - p.desired_px
        W[:2] = -p.gain * damped_pinv(self.jw_hat) @ e
        if self.stage == "retrieve":
            if np.linalg.norm(e) < p.retrieval_done_px:
                self._good_since = t if self._good_since is None else self._good_since
                if t - self._good_since >= p.retrieval_done_hold_s:
                    self._enter(t, "position")
            else:
                self._good_since = None
        elif depth is not None:
            W[3] = p.depth_gain * (depth.value - p.depth_target_m)
            self._depth_seen = True
        elif not self._depth_seen and self._approached < p.approach_max_m:
            W[3] = p.approach_mps
            self._approached += p.approach_mps * dt
        return W


class KrupaLaw:
    """The stages as a controller (parts.py): the measurement's "centre" and "depth" (each a
    Measurement above, stamped with its own frame's exposure) to joint rates, W_t through the
    holder's trocar Jacobian J_t (kinematics/rcm.py), damped near singularities."""

    def __init__(self, stages: KrupaController, holder, period_s: float):
        self.stages = stages
        self.holder = holder
        self.period_s = period_s

    def command(self, t: float, measurement, encoders: np.ndarray) -> np.ndarray:
        centre, depth = (measurement.get("centre"), measurement.get("depth")) if measurement else (None, None)
        W = self.stages.command(t, self.period_s, centre, depth)
        return damped_pinv(self.holder.trocar_jacobian(encoders)) @ W
