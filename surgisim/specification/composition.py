"""Composing visual alignments into whole tasks (Jagersand; seed 000, "Composing basic visual
alignments": 1. Parallel, 2. Serial sequencing; "Serial Composition": the linked task primitive
A = (E_init, M, E_final), Task = A1 A2 ... Ak; "More primitives": 4. Guarded move, 5. Open loop
movements; Gridseth & Jagersand, ViTa, ICRA 2016).

Features are named image points: the detector gives {name: (u, v) in pixels, or None when lost}.
  Alignment      a basic alignment (primitives.py) on named points.
  Residual       an error E with dE/d(u, v) of each point it uses. stack() is the AND (parallel)
                 composition T1 ^ T2 = [T1; T2]. chain() is the error's Jacobian in the robot
                 inputs x: sum over the points p that move with x of dE/dy_p J_p, J_p = dy_p/dx
                 (2 x n, e.g. a Broyden estimate, control/uncalibrated.py); other points are static.
  TaskPrimitive  A = (E_init, M, E_final): E_init, the points it uses are visible (it waits, the
                 robot still, until they are) and then its `start` predicates hold (else the
                 sequence fails); M, alignments kept at zero while it runs (stacked
                 under the goal in the command); E_final, |E_goal| < done for `hold` consecutive
                 samples (2-norm of the goal rows only).
  GuardedMove    a constant input velocity until a predicate on the features holds; it fails if
                 that takes longer than max_s. Without a predicate: an open-loop move of max_s.
  Sequence       runs the stages in order: which is active, when each started, done or failed.
While a running primitive has lost a point, the command is empty (hold still) and its hold count
restarts. Visible(names) and Below(alignment, limit) are the predicates.

TOML (build_sequence): a list of stage tables, in order.
  {error = KIND, <its points>, done_px = 0.5, hold = 5, start = PREDICATE, maintain = [ALIGNMENT]}
  {move = [input rates, units/s], until = PREDICATE, max_s = 2.0}
  KIND and its point keys (feature names; the moving point or points first, then the target):
    point_to_point: point, target          point_to_line: point, line = [a, b]
    line_to_line: points = [a, b], line = [c, d]    parallel: points = [a, b], line = [c, d]
    point_to_ellipse: point, ellipse = [u, v, a, b, angle_rad] (pixels, see ellipse_conic)
  ALIGNMENT: {error = KIND, <its points>}.
  PREDICATE: {visible = [names]}, or {error = KIND, <its points>, below_px = 3.0}.
  hold defaults to 1; start, maintain and until are optional.
Each mistake raises one ScenarioError line "WHERE: key[i].field: expected ..., got ...".
"""
import difflib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from surgisim.errors import ScenarioError, shown
from surgisim.fields import check_value
from surgisim.specification import primitives

KINDS = {  # primitive -> (function, number of points)
    "point_to_point": (primitives.point_to_point, 2),
    "point_to_line": (primitives.point_to_line, 3),
    "line_to_line": (primitives.line_to_line, 4),
    "parallel": (primitives.parallel, 4),
    "point_to_conic": (primitives.point_to_conic, 1),
}


@dataclass(frozen=True)
class Residual:
    error: np.ndarray     # (r,)
    jacobian: dict        # point name -> (r, 2): dE/d(u, v)

    def chain(self, point_jacobians: dict) -> np.ndarray:
        """dE/dx (r x n) = sum of dE/dy_p @ J_p over the points p in point_jacobians (J_p 2 x n)."""
        moving = [name for name in self.jacobian if name in point_jacobians]
        if not moving:
            raise ValueError(f"none of the points {sorted(self.jacobian)} moves with the inputs")
        return sum(self.jacobian[name] @ np.asarray(point_jacobians[name]) for name in moving)


def stack(residuals) -> Residual:
    """AND: the errors stacked, each point's Jacobian block zero in the rows that do not use it."""
    rows = np.cumsum([0] + [len(r.error) for r in residuals])
    names = dict.fromkeys(name for r in residuals for name in r.jacobian)
    jacobian = {name: np.zeros((rows[-1], 2)) for name in names}
    for r, top, bottom in zip(residuals, rows[:-1], rows[1:]):
        for name, block in r.jacobian.items():
            jacobian[name][top:bottom] = block
    return Residual(np.concatenate([r.error for r in residuals]), jacobian)


@dataclass(frozen=True, eq=False)
class Alignment:
    """KINDS[kind] on the named points, in the primitive's argument order (conic for point_to_conic)."""

    kind: str
    points: tuple[str, ...]
    conic: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in KINDS or len(self.points) != KINDS[self.kind][1]:
            raise ValueError(f"Alignment: {self.kind!r} with points {self.points}")

    def evaluate(self, features: dict) -> Residual | None:
        """The residual, or None when a point is not visible or the geometry is degenerate (the
        two points of a line on top of each other: no line, no finite error)."""
        ys = [features.get(name) for name in self.points]
        if any(y is None for y in ys):
            return None
        fn = KINDS[self.kind][0]
        with np.errstate(divide="ignore", invalid="ignore"):
            e, J = fn(*ys, self.conic) if self.kind == "point_to_conic" else fn(*ys)
        if not (np.all(np.isfinite(e)) and np.all(np.isfinite(J))):
            return None
        jacobian: dict = {}
        for i, name in enumerate(self.points):
            jacobian[name] = jacobian.get(name, 0.0) + J[:, 2 * i:2 * i + 2]
        return Residual(e, jacobian)

    def __str__(self) -> str:
        return f"{self.kind}({', '.join(self.points)})"


def evaluate(alignments, features: dict) -> Residual | None:
    """The AND of alignments, or None when one of their points is not visible."""
    residuals = [a.evaluate(features) for a in alignments]
    return None if any(r is None for r in residuals) else stack(residuals)


@dataclass(frozen=True)
class Visible:
    names: tuple[str, ...]

    def __call__(self, features: dict) -> bool:
        return all(features.get(name) is not None for name in self.names)

    def __str__(self) -> str:
        return f"visible({', '.join(self.names)})"


@dataclass(frozen=True, eq=False)
class Below:
    """|E| < limit (2-norm; false while a point is not visible)."""

    alignment: Alignment
    limit: float

    def __call__(self, features: dict) -> bool:
        r = self.alignment.evaluate(features)
        return r is not None and float(np.linalg.norm(r.error)) < self.limit

    def __str__(self) -> str:
        return f"|{self.alignment}| < {self.limit:g}"


@dataclass(frozen=True, eq=False)
class TaskPrimitive:
    goal: tuple[Alignment, ...]
    done: float                         # E_final: |E_goal| < done (pixels for all but raw conics) ...
    hold: int = 1                       # ... for this many consecutive samples
    maintain: tuple[Alignment, ...] = ()
    start: tuple = ()                   # E_init predicates (Visible, Below), besides its points being visible

    def initial(self) -> tuple:
        points = dict.fromkeys(p for a in self.goal + self.maintain for p in a.points)
        return (Visible(tuple(points)),) + self.start


@dataclass(frozen=True, eq=False)
class GuardedMove:
    velocity: np.ndarray                # input units / s
    max_s: float
    until: Callable[[dict], bool] | None = None   # a predicate; None: an open-loop move


@dataclass(frozen=True)
class Command:
    """What the controller does this sample: servo residual to zero, or move at velocity (input
    units/s), or neither (hold still)."""

    residual: Residual | None = None
    velocity: np.ndarray | None = None


class Sequence:
    """The serial composition A1 A2 ... Ak; call update() once per control sample."""

    def __init__(self, stages):
        self.stages = tuple(stages)
        self.index = 0
        self.status = "running"               # "running", "done" or "failed"
        self.reason = ""                      # why it failed
        self.log: list[tuple[float, int]] = []  # (time s, stage index) as each stage starts
        self._t0: float | None = None
        self._count = 0

    def update(self, t: float, features: dict) -> Command:
        """Check conditions on the features measured at time t (s); return the command."""
        while self.status == "running":
            stage = self.stages[self.index]
            if self._t0 is None:
                initial = stage.initial() if isinstance(stage, TaskPrimitive) else ()
                if initial and not initial[0](features):   # its points not all in view: wait, still
                    return Command()
                unmet = [str(p) for p in initial if not p(features)]
                if unmet:
                    self._fail(f"initial condition not met: {'; '.join(unmet)}")
                    break
                self._t0, self._count = t, 0
                self.log.append((t, self.index))
            command = self._run(stage, t, features)
            if command is not None:
                return command
            self.index, self._t0 = self.index + 1, None
            if self.index == len(self.stages):
                self.status = "done"
        return Command()

    def _fail(self, why: str) -> None:
        self.status, self.reason = "failed", f"stage {self.index}: {why}"

    def _run(self, stage, t: float, features: dict) -> Command | None:
        """The stage's command, or None once its final condition holds."""
        if isinstance(stage, GuardedMove):
            if stage.until is not None and stage.until(features):
                return None
            if t - self._t0 >= stage.max_s:
                if stage.until is None:
                    return None
                self._fail(f"{stage.until} not reached within {stage.max_s:g} s")
                return Command()
            return Command(velocity=stage.velocity)
        goal = evaluate(stage.goal, features)
        if goal is None:
            self._count = 0
            return Command()
        self._count = self._count + 1 if float(np.linalg.norm(goal.error)) < stage.done else 0
        if self._count >= stage.hold:
            return None
        # the maintained rows under the goal's; no residual (hold still) while one of their points is lost
        return Command(residual=evaluate(stage.goal + stage.maintain, features) if stage.maintain else goal)


# ---- TOML ----

ERRORS = {  # TOML error -> its point keys, in the primitive's argument order
    "point_to_point": ("point", "target"),
    "point_to_line": ("point", "line"),
    "line_to_line": ("points", "line"),
    "parallel": ("points", "line"),
    "point_to_ellipse": ("point", "ellipse"),
}
EXPECTED = {
    "point": "a feature name", "target": "a feature name",
    "line": "a list of 2 feature names", "points": "a list of 2 feature names",
    "ellipse": "[u, v, a, b, angle_rad] with semi-axes a, b > 0 (pixels)",
    "done_px": "a finite number > 0", "below_px": "a finite number > 0", "max_s": "a finite number > 0",
    "error": f"one of {', '.join(map(repr, ERRORS))}",
}
_POSITIVE = {"kind": "float", "lo": 0.0, "lo_open": True}   # field rules, as surgisim/fields.py checks them


def _vector(n: int | None) -> dict:
    return {"kind": "vector", "n": n, "allow_empty": False}


def _keys(where: str, path: str, table: dict, allowed, required) -> None:
    for k in table:
        if k not in allowed:
            hint = difflib.get_close_matches(k, list(allowed), n=1, cutoff=0.5)
            raise ScenarioError(f"{where}: {path}.{shown(k)}: unknown key"
                                + (f" (did you mean {hint[0]!r}?)" if hint else f" (valid: {', '.join(allowed)})"))
    for k in required:
        if k not in table:
            raise ScenarioError(f"{where}: {path}.{k}: missing; expected {EXPECTED[k]}")


def _names(where: str, key: str, value, count: int | None, features) -> list[str]:
    """count names in a list, or one name as a string when count is None."""
    names = [value] if count is None else value
    if not (isinstance(names, list) and len(names) == (count or 1)
            and all(isinstance(n, str) and n in features for n in names)):
        what = "a feature name" if count is None else f"a list of {count} feature names"
        raise ScenarioError(f"{where}: {key}: expected {what} from {', '.join(map(repr, sorted(features)))}, "
                            f"got {value!r}")
    return names


def _alignment(where: str, path: str, table, features, extra=(), required=()) -> Alignment:
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}: {path}: expected a table with error = KIND and its points, got {table!r}")
    kind = table.get("error")
    if not isinstance(kind, str) or kind not in ERRORS:
        raise ScenarioError(f"{where}: {path}.error: expected {EXPECTED['error']}, got {kind!r}")
    keys = ERRORS[kind]
    _keys(where, path, table, ("error", *keys, *extra, *required), ("error", *keys, *required))
    points, conic = [], None
    for k in keys:
        if k == "ellipse":
            u, v, a, b, angle = check_value(where, f"{path}.ellipse", table[k], _vector(5))
            if a <= 0 or b <= 0:
                raise ScenarioError(f"{where}: {path}.ellipse: expected {EXPECTED['ellipse']}, got {table[k]!r}")
            conic = primitives.ellipse_conic((u, v), (a, b), angle)
            continue
        names = _names(where, f"{path}.{k}", table[k], None if k in ("point", "target") else 2, features)
        if any(n in points for n in names) or len(set(names)) < len(names):
            raise ScenarioError(f"{where}: {path}.{k}: expected names distinct from the alignment's other "
                                f"points, got {table[k]!r}")
        points += names
    return Alignment("point_to_conic" if kind == "point_to_ellipse" else kind, tuple(points), conic)


def _predicate(where: str, path: str, table, features):
    if isinstance(table, dict) and "visible" in table:
        _keys(where, path, table, ("visible",), ())
        names = table["visible"]
        if not isinstance(names, list) or not names:
            raise ScenarioError(f"{where}: {path}.visible: expected a non-empty list of feature names, "
                                f"got {names!r}")
        return Visible(tuple(_names(where, f"{path}.visible", names, len(names), features)))
    if not isinstance(table, dict) or "error" not in table:
        raise ScenarioError(f"{where}: {path}: expected {{visible = [names]}} or {{error = KIND, its points, "
                            f"below_px = X}}, got {table!r}")
    alignment = _alignment(where, path, table, features, required=("below_px",))
    return Below(alignment, check_value(where, f"{path}.below_px", table["below_px"], _POSITIVE))


def _stage(where: str, path: str, row, features, n_inputs):
    if not isinstance(row, dict) or ("error" in row) == ("move" in row):
        raise ScenarioError(f"{where}: {path}: expected a table with either error = KIND or move = [rates], "
                            f"got {row!r}")
    if "move" in row:
        _keys(where, path, row, ("move", "until", "max_s"), ("max_s",))
        velocity = check_value(where, f"{path}.move", row["move"], _vector(n_inputs))
        max_s = check_value(where, f"{path}.max_s", row["max_s"], _POSITIVE)
        until = _predicate(where, f"{path}.until", row["until"], features) if "until" in row else None
        return GuardedMove(np.array(velocity), max_s, until)
    goal = _alignment(where, path, row, features, extra=("hold", "start", "maintain"), required=("done_px",))
    done = check_value(where, f"{path}.done_px", row["done_px"], _POSITIVE)
    hold = check_value(where, f"{path}.hold", row.get("hold", 1), {"kind": "int", "lo": 1})
    start = (_predicate(where, f"{path}.start", row["start"], features),) if "start" in row else ()
    maintain = row.get("maintain", [])
    if not isinstance(maintain, list):
        raise ScenarioError(f"{where}: {path}.maintain: expected a list of {{error = KIND, its points}} tables, "
                            f"got {maintain!r}")
    kept = tuple(_alignment(where, f"{path}.maintain[{j}]", t, features) for j, t in enumerate(maintain))
    return TaskPrimitive((goal,), done, hold, kept, start)


def build_sequence(where: str, key: str, rows: list, features: set, n_inputs: int | None = None) -> tuple:
    """The stages described by TOML rows (schema in the module docstring), for Sequence(stages).
    where: the file, for messages; key: the rows' key ("sequence"); features: the detector's
    point names; n_inputs: the length a move's rates must have (any when None)."""
    if not isinstance(rows, list) or not rows:
        raise ScenarioError(f"{where}: {key}: expected a non-empty list of stage tables, got {rows!r}")
    return tuple(_stage(where, f"{key}[{i}]", row, set(features), n_inputs) for i, row in enumerate(rows))
