"""Scenario files: TOML -> validated, frozen dataclasses (surgisim/sections.py).

A scenario has an optional top-level `task` (which tables it reads, see sections.TASKS) and
`description`, its tables, a [[sequence]] of visual alignments for the tasks that read one, and
[expect]: pass criteria on metrics, e.g. final_error_px = "< 0.5" or iterations = "191 +- 3".
Every user mistake becomes one ScenarioError line naming the file, the key and what was
expected; unknown keys are rejected with the nearest valid key suggested.
"""
import dataclasses
import difflib
import math
import operator
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from surgisim import data
from surgisim.errors import ScenarioError
from surgisim.fields import check_value, plain_rules, resolve
from surgisim.parts import law_class
from surgisim.sections import TASKS
from surgisim.specification import build_sequence

__all__ = ["Scenario", "ScenarioError", "load", "find", "is_path", "resolve", "scenario_dir", "parse_override"]

_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq}


@dataclass(frozen=True)
class Criterion:
    """A pass criterion on one metric, e.g. final_error_px < 0.5."""

    metric: str
    op: str               # <, <=, >, >=, ==, or +- (within tolerance of value)
    value: float
    tolerance: float = 0.0

    def holds(self, metrics: dict) -> bool:
        got = metrics.get(self.metric)
        if got is None or isinstance(got, (str, list)):
            return False
        if self.op == "+-":
            return abs(got - self.value) <= self.tolerance
        return bool(_OPS[self.op](got, self.value))

    def __str__(self) -> str:
        if self.op == "+-":
            return f"{self.metric} = {self.value:g} +- {self.tolerance:g}"
        return f"{self.metric} {self.op} {self.value:g}"


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; its tables read as attributes (scenario.camera.fx)."""

    name: str
    source: str
    description: str
    task: str
    sections: dict
    expect: tuple[Criterion, ...]

    def __getattr__(self, section: str):
        try:
            return self.__dict__["sections"][section]
        except KeyError:
            raise AttributeError(section) from None


def scenario_dir() -> Path:
    """The bundled scenarios (surgisim/data.py: the repository's scenarios/ in a checkout)."""
    return data.root() / "scenarios"


def is_path(name_or_path: str | Path) -> bool:
    """A scenario argument names a file when it ends in .toml or has a folder separator; else it
    is the name of a bundled scenario (whatever files the current directory holds)."""
    if isinstance(name_or_path, Path):
        return True
    seps = [os.sep] + ([os.altsep] if os.altsep else [])
    return Path(name_or_path).suffix == ".toml" or any(sep in name_or_path for sep in seps)


def find(name_or_path: str | Path) -> Path:
    """A bundled scenario by name (scenarios/NAME.toml) or a scenario file by path (see is_path)."""
    if is_path(name_or_path):
        p = Path(name_or_path)
        if p.is_dir():
            raise ScenarioError(f"{p}: expected a scenario file (.toml), got a folder")
        if not p.is_file():
            raise ScenarioError(f"{p}: no such scenario file")
        return p
    candidate = scenario_dir() / f"{name_or_path}.toml"
    if not candidate.is_file():
        names = sorted(f.stem for f in scenario_dir().glob("*.toml"))
        hint = difflib.get_close_matches(name_or_path, names, n=1)
        raise ScenarioError(f"no scenario named {name_or_path!r}" + (f" (did you mean {hint[0]!r}?)" if hint else "")
                            + f"; available: {', '.join(names)} (a scenario file's path needs .toml or a folder: "
                            f"./{name_or_path}.toml)")
    return candidate


def _suggest(key: str, valid) -> str:
    hint = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    return f" (did you mean {hint[0]!r}?)" if hint else f" (valid: {', '.join(valid)})"


def _with_law(section_cls, where: str, section: str, table: dict):
    """A table with a `law` key (parts.py) reads the law's own keys too: its class is the table's
    fields plus those of the law's Params."""
    fields = {f.name: f for f in dataclasses.fields(section_cls)}
    if "law" not in fields:
        return section_cls
    spec = check_value(where, f"{section}.law", table.get("law", fields["law"].default), fields["law"].metadata)
    law = law_class(spec, f"{section}.law", where)
    params = getattr(law, "Params", None)
    if params is None:
        return section_cls
    own = [f for f in dataclasses.fields(params) if f.name not in fields]
    missing = [f.name for f in own if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise ScenarioError(f"{where}: {section}.law: expected a default for every key of {spec}.Params, "
                            f"got none for {', '.join(missing)}")
    clash = [f.name for f in dataclasses.fields(params) if f.name in fields]
    if clash:
        raise ScenarioError(f"{where}: {section}.law: expected {spec}.Params without the task's own keys, "
                            f"got {', '.join(clash)}")
    return dataclasses.make_dataclass(
        f"{section_cls.__name__}With{law.__name__}",
        [(f.name, f.type, dataclasses.field(default=f.default, default_factory=f.default_factory,
                                             metadata=f.metadata or plain_rules(f.default, f.default_factory)))
         for f in own], bases=(section_cls,), frozen=True)


def _build(section_cls, where: str, section: str, table: dict, base: Path, overridden: set):
    """A section's dataclass from its table; relative paths are looked for in base (the scenario's
    folder) or, for --set values (overridden), the current directory, then in the bundled data."""
    section_cls = _with_law(section_cls, where, section, table)
    fields = {f.name: f for f in dataclasses.fields(section_cls)}
    values = {}
    for key, value in table.items():
        if key not in fields:
            raise ScenarioError(f"{where}: unknown key {section}.{key}{_suggest(key, fields)}")
        values[key] = check_value(where, f"{section}.{key}", value, fields[key].metadata,
                                  Path.cwd() if (section, key) in overridden else base)
    return section_cls(**values)


def _criteria(where: str, table: dict, metrics: tuple) -> tuple[Criterion, ...]:
    out = []
    for metric, rule in table.items():
        if metric not in metrics:
            raise ScenarioError(f"{where}: unknown metric expect.{metric}{_suggest(metric, metrics)}")
        text = str(rule).strip()
        op = next((o for o in ("<=", ">=", "==", "<", ">") if text.startswith(o)), None)
        tolerance = 0.0
        try:
            if op is None and "+-" in text:
                op = "+-"
                value, tolerance = (float(part) for part in text.split("+-"))
            else:
                value = float(text[len(op):]) if op else math.nan
        except ValueError:
            op = None
        if op is None or tolerance < 0:
            raise ScenarioError(f"{where}: expect.{metric}: expected a criterion like \"< 0.5\" or \"191 +- 3\", "
                                f"got {rule!r}")
        out.append(Criterion(metric, op, value, tolerance))
    return tuple(out)


def _sequence(where: str, rows, task) -> tuple | None:
    """The [[sequence]] of visual alignments (specification/composition.py), for the tasks that read one."""
    if not task.sequence:
        if rows is not None:
            raise ScenarioError(f"{where}: unknown section [[sequence]] (this task reads none)")
        return None
    if not isinstance(rows, list) or not rows:
        raise ScenarioError(f"{where}: sequence: expected one or more [[sequence]] tables (visual alignments), "
                            f"got {rows!r}")
    stages = build_sequence(where, "sequence", rows, set(task.sequence), task.sequence_inputs)
    moving = task.sequence[0]
    for i, stage in enumerate(stages):
        for alignment in getattr(stage, "goal", ()) + getattr(stage, "maintain", ()):
            if moving not in alignment.points:
                raise ScenarioError(f"{where}: sequence[{i}]: expected alignments that use {moving!r} (the point the "
                                    f"robot moves), got {alignment}")
    return stages


def parse_override(text: str) -> tuple[str, str, object]:
    """'section.key=value' -> (section, key, value); value read as a TOML literal, else a string."""
    lhs, eq, rhs = text.partition("=")
    section, dot, key = lhs.strip().partition(".")
    if not eq or not dot or not key:
        raise ScenarioError(f"--set {text!r}: expected section.key=value")
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()
    return section, key, value


def load(name_or_path: str | Path, overrides: tuple[str, ...] = ()) -> Scenario:
    """Read, override and validate a scenario. Raises ScenarioError with a one-line message."""
    source = find(name_or_path)
    where = str(source)
    try:
        raw = tomllib.loads(source.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise ScenarioError(f"{where}: cannot read the scenario file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{where}: expected a TOML scenario file (UTF-8 text), got a binary file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    task_name = raw.pop("task", "centering")
    if task_name not in TASKS:
        raise ScenarioError(f"{where}: task: expected one of {', '.join(map(repr, TASKS))}, got {task_name!r}")
    task = TASKS[task_name]
    tables = [*task.sections, "expect"]
    overridden = set()
    for text in overrides:
        section, key, value = parse_override(text)
        if section not in tables:
            raise ScenarioError(f"--set {text!r}: unknown section {section!r}{_suggest(section, tables)}")
        raw.setdefault(section, {})[key] = value
        overridden.add((section, key))
    description = raw.pop("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{where}: description: expected a string, got {description!r}")
    sequence = _sequence(where, raw.pop("sequence", None), task)
    for section, table in raw.items():
        if section not in tables:
            raise ScenarioError(f"{where}: unknown section [{section}]{_suggest(section, tables)}")
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: {section}: expected a [{section}] table, got {table!r}")
    base = source.resolve().parent
    built = {s: _build(cls, where, s, raw.get(s, {}), base, overridden) for s, cls in task.sections.items()}
    if sequence is not None:
        built["sequence"] = sequence
    scenario = Scenario(name=source.stem, source=where, description=description, task=task_name, sections=built,
                        expect=_criteria(where, raw.get("expect", {}), task.metrics))
    for check in CHECKS[task_name]:
        check(where, scenario)
    return scenario


def _whole_steps(where: str, key: str, period: float, dt: float) -> None:
    steps = period / dt
    if abs(steps - round(steps)) > 1e-6 or round(steps) < (1 if key.endswith("_hz") else 0):
        raise ScenarioError(f"{where}: {key}: expected a period that is a whole number of run.physics_dt_s "
                            f"({dt:g} s), got {period:g} s")


def _check_lens(where: str, c) -> None:
    """A [camera] table's clipping planes in order and its principal point inside the image."""
    if c.far_m <= c.near_m:
        raise ScenarioError(f"{where}: camera.far_m: expected a number > camera.near_m ({c.near_m:g}), got {c.far_m:g}")
    for key, value, size in (("camera.cx", c.cx, c.width), ("camera.cy", c.cy, c.height)):
        if not 0 <= value <= size - 1:
            raise ScenarioError(f"{where}: {key}: expected a principal point inside the image (0 .. {size - 1}), "
                                f"got {value:g}")


def _check_loop(where: str, s: Scenario) -> None:
    """Rules that relate several keys of a task in the rendered loop (runner.Loop)."""
    dt = s.run.physics_dt_s
    _whole_steps(where, "camera.rate_hz", 1.0 / s.camera.rate_hz, dt)
    _whole_steps(where, "controller.rate_hz", 1.0 / s.controller.rate_hz, dt)
    _whole_steps(where, "camera.latency_s", s.camera.latency_s, dt)
    _whole_steps(where, "controller.compute_delay_s", s.controller.compute_delay_s, dt)
    _check_lens(where, s.camera)
    desired = getattr(s.controller, "desired_px", ())
    if desired and not (0 <= desired[0] <= s.camera.width - 1 and 0 <= desired[1] <= s.camera.height - 1):
        raise ScenarioError(f"{where}: controller.desired_px: expected a pixel inside the "
                            f"{s.camera.width}x{s.camera.height} image, got {list(s.controller.desired_px)}")
    if getattr(s.controller, "intrinsics", ()):
        fx, fy, cx, cy = s.controller.intrinsics
        if not (fx > 0 and fy > 0 and 0 <= cx <= s.camera.width - 1 and 0 <= cy <= s.camera.height - 1):
            raise ScenarioError(f"{where}: controller.intrinsics: expected [fx > 0, fy > 0, cx, cy] with the "
                                f"principal point inside the image, got {list(s.controller.intrinsics)}")
    if "laser" in s.sections and s.laser.origin_m == s.laser.aim_m:
        raise ScenarioError(f"{where}: laser.aim_m: expected a point other than laser.origin_m, got {list(s.laser.aim_m)}")
    if "lights" in s.sections and s.lights.exposure_s >= 1.0 / s.camera.rate_hz:
        raise ScenarioError(f"{where}: lights.exposure_s: expected less than a camera period "
                            f"({1.0 / s.camera.rate_hz:g} s), got {s.lights.exposure_s:g}")
    if s.run.duration_s <= s.camera.latency_s:
        raise ScenarioError(f"{where}: run.duration_s: expected more than camera.latency_s ({s.camera.latency_s:g} s) "
                            f"so that a frame reaches vision, got {s.run.duration_s:g}")
    if s.vision.max_area_px < s.vision.min_area_px:
        raise ScenarioError(f"{where}: vision.max_area_px: expected an integer >= vision.min_area_px "
                            f"({s.vision.min_area_px}), got {s.vision.max_area_px}")


def _check_fixed_camera(where: str, s: Scenario) -> None:
    """A laparoscope held still (look_at): a view direction that fixes the image's up."""
    view = np.subtract(s.camera.target_m, s.camera.eye_m)
    if np.linalg.norm(view) == 0 or np.linalg.norm(np.cross(view, [0.0, 1.0, 0.0])) < 1e-6 * np.linalg.norm(view):
        raise ScenarioError(f"{where}: camera.target_m: expected a point away from camera.eye_m, not straight "
                            f"along the world y axis, got {list(s.camera.target_m)}")


def _check_krupa(where: str, s: Scenario) -> None:
    """The krupa task's relations between keys."""
    for key, rows, index, what in (("phantom.flashers", s.phantom.flashers, 2, "a frequency_hz > 0"),
                                   ("phantom.bright_patches", s.phantom.bright_patches, 2, "a radius_m > 0")):
        for row in rows:
            if not row[index] > 0:
                raise ScenarioError(f"{where}: {key}: expected rows with {what}, got {list(row)}")
    offsets = s.instrument.led_offsets_m
    if not offsets[0] < offsets[1] < offsets[2]:
        raise ScenarioError(f"{where}: instrument.led_offsets_m: expected increasing distances (tip-most first), "
                            f"got {list(offsets)}")
    ctl = s.controller
    if ctl.jw_px_per_rad and abs(np.linalg.det(np.reshape(ctl.jw_px_per_rad, (2, 2)))) < 1e-9:
        raise ScenarioError(f"{where}: controller.jw_px_per_rad: expected an invertible 2x2 matrix, "
                            f"got {list(ctl.jw_px_per_rad)}")
    periods = ctl.identify_time_s * ctl.rate_hz
    if abs(periods - round(periods)) > 1e-6 or round(periods) < 1:
        raise ScenarioError(f"{where}: controller.identify_time_s: expected a whole number of control periods "
                            f"({1.0 / ctl.rate_hz:g} s), got {ctl.identify_time_s:g}")
    if ctl.identify_settle_s < ctl.compute_delay_s:
        raise ScenarioError(f"{where}: controller.identify_settle_s: expected at least controller.compute_delay_s "
                            f"({ctl.compute_delay_s:g} s), got {ctl.identify_settle_s:g}")


def _check_points(where: str, s: Scenario) -> None:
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


def _check_gains(where: str, s: Scenario) -> None:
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


def _check_uncalibrated(where: str, s: Scenario) -> None:
    J = s.controller.jacobian_px_per_rad
    if J and abs(np.linalg.det(np.reshape(J, (2, 2)))) < 1e-9 * max(np.abs(J)) ** 2:
        raise ScenarioError(f"{where}: controller.jacobian_px_per_rad: expected an invertible 2x2 matrix "
                            f"[J11, J12, J21, J22], got {list(J)}")


def _check_berry(where: str, s: Scenario) -> None:
    """The berry task (a free camera stepped once per frame): latency in whole frames, a lens and
    principal point that make sense, a travel direction, a colour range, a start pose. (A run
    that ends before navigation.start_s is a positioning run; its travel metrics are None.)"""
    c, nav, vision = s.camera, s.navigation, s.vision
    frames = c.latency_s * c.rate_hz
    if abs(frames - round(frames)) > 1e-6:
        raise ScenarioError(f"{where}: camera.latency_s: expected a whole number of camera periods "
                            f"({1.0 / c.rate_hz:g} s), got {c.latency_s:g}")
    _check_lens(where, c)
    if not any(nav.velocity_mps):
        raise ScenarioError(f"{where}: navigation.velocity_mps: expected a non-zero [Vx, Vy] (it sets the "
                            f"direction of travel and the axis Delta), got {list(nav.velocity_mps)}")
    if vision.hsv_high[0] > 179 or any(lo > hi for lo, hi in zip(vision.hsv_low, vision.hsv_high)):
        raise ScenarioError(f"{where}: vision.hsv_high: expected [H <= 179, S, V] each >= vision.hsv_low "
                            f"{list(vision.hsv_low)}, got {list(vision.hsv_high)}")
    if not s.controller.desired_size_px < min(c.width, c.height):
        raise ScenarioError(f"{where}: controller.desired_size_px: expected less than the image's smaller side "
                            f"({min(c.width, c.height)} px), got {s.controller.desired_size_px:g}")
    view = np.subtract(s.start.target_m, s.start.eye_m)
    if np.linalg.norm(np.cross(view, [0.0, 1.0, 0.0])) < 1e-6:
        raise ScenarioError(f"{where}: start.target_m: expected a point away from start.eye_m, not straight "
                            f"along the world y axis, got {list(s.start.target_m)}")


def _check_heart(where: str, s: Scenario) -> None:
    """The heart task: the take-over while the heart is still (the tissue's plane is fitted from
    the beam points swept before it)."""
    if s.tracking.start_s > s.motion.start_s:
        raise ScenarioError(f"{where}: tracking.start_s: expected at most motion.start_s "
                            f"({s.motion.start_s:g} s): the tissue's plane is fitted from the beam points "
                            f"swept before the take-over, while the heart is still")


def _check_endoscope(where: str, s: Scenario) -> None:
    """The endoscope task: rates and delays in whole physics steps, control at the camera's rate,
    the identification over (the organ still) before the breathing starts, a breathing to learn."""
    c, ctl, mo, v, dt = s.camera, s.controller, s.motion, s.vision, s.run.physics_dt_s
    for key, period in (("camera.rate_hz", 1.0 / c.rate_hz), ("camera.latency_s", c.latency_s),
                        ("controller.compute_delay_s", ctl.compute_delay_s)):
        _whole_steps(where, key, period, dt)
    _check_lens(where, c)
    if abs(ctl.rate_hz - c.rate_hz) > 1e-9:
        raise ScenarioError(f"{where}: controller.rate_hz: expected camera.rate_hz ({c.rate_hz:g}: one command per "
                            f"frame), got {ctl.rate_hz:g}")
    if ctl.q_taps % 2 == 0:
        raise ScenarioError(f"{where}: controller.q_taps: expected an odd number (a zero-phase filter), got {ctl.q_taps}")
    if not ctl.period_min_s < 1.0 / ctl.breathing_hz < ctl.period_max_s:
        raise ScenarioError(f"{where}: controller.breathing_hz: expected a period 1 / breathing_hz between "
                            f"controller.period_min_s ({ctl.period_min_s:g} s) and period_max_s "
                            f"({ctl.period_max_s:g} s), got {ctl.breathing_hz:g}")
    if ctl.lead_frames + ctl.q_taps // 2 >= ctl.period_min_s * ctl.rate_hz:
        raise ScenarioError(f"{where}: controller.lead_frames: expected lead_frames + q_taps // 2 < the shortest "
                            f"period in frames ({ctl.period_min_s * ctl.rate_hz:g}), got {ctl.lead_frames}")
    loop = c.latency_s + ctl.compute_delay_s + 1.0 / c.rate_hz
    if ctl.identify_settle_s < loop:
        raise ScenarioError(f"{where}: controller.identify_settle_s: expected at least camera.latency_s + "
                            f"controller.compute_delay_s + a frame ({loop:g} s), got {ctl.identify_settle_s:g}")
    identification = 5 * ctl.identify_settle_s
    if mo.start_s < identification:
        raise ScenarioError(f"{where}: motion.start_s: expected the organ still until the identification is over "
                            f"(>= 5 x controller.identify_settle_s = {identification:g} s), got {mo.start_s:g}")
    if not mo.breathing_hz > 0:
        raise ScenarioError(f"{where}: motion.breathing_hz: expected a breathing rate > 0 (the disturbance to "
                            f"reject), got {mo.breathing_hz:g}")
    if v.template_px + 2 * v.search_px > min(c.width, c.height):
        raise ScenarioError(f"{where}: vision.search_px: expected vision.template_px + 2 search_px <= the image's "
                            f"smaller side ({min(c.width, c.height)} px), got {v.search_px}")


def _check_breathing(where: str, s: Scenario) -> None:
    """The breathing task: a breathing organ, and nominal rates its predictor can start from."""
    ctl = s.controller
    if s.motion.breathing_hz <= 0:
        raise ScenarioError(f"{where}: motion.breathing_hz: expected a breathing rate > 0 (the task's settling "
                            f"time and metrics count breathing periods), got {s.motion.breathing_hz:g}")
    if ctl.breathing_hz <= 0 and ctl.heart_hz <= 0:
        raise ScenarioError(f"{where}: controller.breathing_hz: expected a nominal rate > 0 for the predictor "
                            f"(or controller.heart_hz), got {ctl.breathing_hz:g}")
    if ctl.breathing_hz > 0 and 0 < ctl.heart_hz <= ctl.breathing_hz:
        raise ScenarioError(f"{where}: controller.heart_hz: expected a rate above controller.breathing_hz "
                            f"({ctl.breathing_hz:g} Hz), got {ctl.heart_hz:g}")


#: The cross-key rules of each task.
CHECKS = {"centering": (_check_loop,), "krupa": (_check_loop, _check_fixed_camera, _check_krupa),
          "uncalibrated": (_check_loop, _check_uncalibrated),
          "alignment": (_check_loop, _check_fixed_camera, _check_uncalibrated),
          "breathing": (_check_loop, _check_breathing),
          "heart": (_check_loop, _check_fixed_camera, _check_krupa, _check_heart),
          "visp_four_points": (_check_points, _check_gains), "discrete_delay": (_check_points,),
          "berry": (_check_berry,), "endoscope": (_check_endoscope,)}
