"""Scenario files: TOML -> validated, frozen dataclasses.

A scenario has sections [robot] [camera] [phantom] [laser] [vision] [controller] [run] and
[expect] (pass criteria on metrics, e.g. final_error_px = "< 0.5"), and an optional top-level
description. Every user mistake becomes one ScenarioError line naming the file, the key and what
was expected; unknown keys are rejected with the nearest valid key suggested.
Units are in the key names where they are not SI: *_deg degrees, *_px pixels, *_hz hertz.
"""
import dataclasses
import difflib
import math
import operator
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import cv2

from surgisim import ROOT
from surgisim.metrics import METRICS


class ScenarioError(Exception):
    """A user's mistake in a scenario or an override: its message is one line for the terminal."""


def _spec(default, kind, **rules):
    if isinstance(default, list):
        return field(default_factory=lambda: tuple(default), metadata={"kind": kind, **rules})
    return field(default=default, metadata={"kind": kind, **rules})


def num(default, lo=-math.inf, hi=math.inf, lo_open=False):
    return _spec(default, "float", lo=lo, hi=hi, lo_open=lo_open)


def integer(default, lo=-math.inf, hi=math.inf, options=None):
    return _spec(default, "int", lo=lo, hi=hi, options=options)


def choice(default, *options):
    return _spec(default, "choice", options=options if options else None)


def vector(default, n=None, lo=-math.inf, hi=math.inf):
    """A list of n numbers (any length when n is None); an empty list only where the default is
    [] (meaning "derive it": the image centre, the true intrinsics)."""
    return _spec(default, "vector", n=n, lo=lo, hi=hi, allow_empty=not default)


def rows(default, width):
    """A list of rows, each a list of `width` numbers."""
    return _spec(default, "rows", width=width)


def path(default):
    """A file path, relative to the repository root (or absolute); it must exist."""
    return _spec(default, "path")


def image(default):
    """An image file (PNG, JPEG) that OpenCV can read."""
    return _spec(default, "image")


@dataclass(frozen=True)
class Robot:
    urdf: str = path("robots/laparoscope_holder.urdf")
    camera_frame: str = choice("camera_0deg")
    trocar_xyz: tuple = vector([0.0, 0.0, 0.16], n=3)
    trocar_rpy_deg: tuple = vector([180.0, 0.0, 0.0], n=3)
    q0: tuple = vector([0.0, 0.0, 0.07, 0.0], n=4)  # trocar_pitch rad, trocar_yaw rad, insertion m, roll rad


@dataclass(frozen=True)
class Camera:
    fx: float = num(280.0, lo=0.0, lo_open=True)
    fy: float = num(280.0, lo=0.0, lo_open=True)
    cx: float = num(159.5)
    cy: float = num(119.5)
    width: int = integer(320, lo=16, hi=4096)
    height: int = integer(240, lo=16, hi=4096)
    near_m: float = num(0.005, lo=0.0, lo_open=True)
    far_m: float = num(0.5, lo=0.0, lo_open=True)
    rate_hz: float = num(50.0, lo=0.0, lo_open=True)
    latency_s: float = num(0.02, lo=0.0)
    noise_std: float = num(2.0, lo=0.0)  # grey levels, Gaussian, per pixel


@dataclass(frozen=True)
class Phantom:
    organ_mesh: str = path("phantoms/liver.obj")
    organ_texture: str = image("phantoms/liver_texture.png")
    cavity_mesh: str = path("phantoms/cavity.obj")
    cavity_texture: str = image("phantoms/cavity_texture.png")
    position_m: tuple = vector([0.0, 0.0, 0.0], n=3)
    yaw_deg: float = num(0.0)
    highlights: tuple = rows([], width=3)  # specular streaks: [x_m, y_m, heading_deg] each
    highlight_size_m: tuple = vector([0.008, 0.0012], n=2, lo=0.0)


@dataclass(frozen=True)
class Laser:
    origin_m: tuple = vector([0.06, 0.04, 0.16], n=3)
    aim_m: tuple = vector([0.0, 0.0, 0.03], n=3)
    spot_radius_m: float = num(0.0012, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Vision:
    threshold: int = integer(200, lo=1, hi=254)
    min_area_px: int = integer(6, lo=1)
    max_area_px: int = integer(2000, lo=1)
    max_elongation: float = num(2.0, lo=1.0)


@dataclass(frozen=True)
class Controller:
    dof: int = integer(2, options=(2, 4))
    gain: float = num(2.5, lo=0.0)
    interaction: str = choice("current", "current", "desired", "mean")
    depth_m: float = num(0.05, lo=0.0, lo_open=True)
    desired_px: tuple = vector([], n=2)  # empty: the image centre (cx, cy) of the calibration
    intrinsics: tuple = vector([], n=4)  # calibration [fx, fy, cx, cy]; empty: the true camera's
    rate_hz: float = num(50.0, lo=0.0, lo_open=True)
    compute_delay_s: float = num(0.0, lo=0.0)


@dataclass(frozen=True)
class Run:
    duration_s: float = num(5.0, lo=0.0, lo_open=True)
    physics_dt_s: float = num(0.002, lo=1e-5, hi=0.1)
    seed: int = integer(0, lo=0)
    record_image_hz: float = num(25.0, lo=0.0, lo_open=True)


SECTIONS = {"robot": Robot, "camera": Camera, "phantom": Phantom, "laser": Laser,
            "vision": Vision, "controller": Controller, "run": Run}

_OPS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq}


@dataclass(frozen=True)
class Criterion:
    """A pass criterion on one metric, e.g. final_error_px < 0.5."""

    metric: str
    op: str
    value: float

    def holds(self, metrics: dict) -> bool:
        got = metrics.get(self.metric)
        return got is not None and bool(_OPS[self.op](got, self.value))

    def __str__(self) -> str:
        return f"{self.metric} {self.op} {self.value:g}"


@dataclass(frozen=True)
class Scenario:
    name: str
    source: str
    description: str
    robot: Robot
    camera: Camera
    phantom: Phantom
    laser: Laser
    vision: Vision
    controller: Controller
    run: Run
    expect: tuple[Criterion, ...]


def resolve(relative: str) -> Path:
    """A path key's value, resolved against the repository root unless absolute."""
    p = Path(relative)
    return p if p.is_absolute() else ROOT / p


def scenario_dir() -> Path:
    return ROOT / "scenarios"


def find(name_or_path: str) -> Path:
    """A scenario by name (scenarios/NAME.toml) or by path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"{p}: no such scenario file")
        return p
    candidate = scenario_dir() / f"{name_or_path}.toml"
    if not candidate.is_file():
        names = sorted(f.stem for f in scenario_dir().glob("*.toml"))
        hint = difflib.get_close_matches(name_or_path, names, n=1)
        raise ScenarioError(f"no scenario named {name_or_path!r}" + (f" (did you mean {hint[0]!r}?)" if hint else "")
                            + f"; available: {', '.join(names)}")
    return candidate


def _suggest(key: str, valid) -> str:
    hint = difflib.get_close_matches(key, list(valid), n=1, cutoff=0.5)
    return f" (did you mean {hint[0]!r}?)" if hint else f" (valid: {', '.join(valid)})"


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _check(where: str, key: str, value, meta: dict):
    """Validate one value against its field's rules; returns the value converted."""
    kind = meta["kind"]

    def fail(expected):
        raise ScenarioError(f"{where}: {key}: expected {expected}, got {value!r}")

    def bounds_text():
        lo, hi = meta.get("lo", -math.inf), meta.get("hi", math.inf)
        parts = []
        if lo > -math.inf:
            parts.append(f"{'>' if meta.get('lo_open') else '>='} {lo:g}")
        if hi < math.inf:
            parts.append(f"<= {hi:g}")
        return " and ".join(parts)

    def in_bounds(x):
        lo, hi = meta.get("lo", -math.inf), meta.get("hi", math.inf)
        return (x > lo if meta.get("lo_open") else x >= lo) and x <= hi

    if kind in ("float", "int"):
        what = ("an integer" if kind == "int" else "a finite number") + (f" {bounds_text()}" if bounds_text() else "")
        if meta.get("options"):
            what = "one of " + ", ".join(map(str, meta["options"]))
        if not _number(value) or (kind == "int" and not isinstance(value, int)) or not math.isfinite(value) \
                or not in_bounds(value) or (meta.get("options") and value not in meta["options"]):
            fail(what)
        return int(value) if kind == "int" else float(value)
    if kind == "choice":
        options = meta["options"]
        if not isinstance(value, str) or (options and value not in options):
            fail(f"one of {', '.join(map(repr, options))}" if options else "a string")
        return value
    if kind in ("path", "image"):
        if not isinstance(value, str):
            fail("a file path (string)")
        if not resolve(value).is_file():
            raise ScenarioError(f"{where}: {key}: file not found: {resolve(value)}")
        if kind == "image" and cv2.imread(str(resolve(value)), cv2.IMREAD_REDUCED_GRAYSCALE_8) is None:
            raise ScenarioError(f"{where}: {key}: expected an image file (PNG, JPEG), got {resolve(value)}")
        return value
    if kind == "vector":
        n = meta["n"]
        what = f"a list of {n} finite numbers" if n else "a list of finite numbers"
        if meta["allow_empty"]:
            what += " (or [])"
        if not isinstance(value, list) or not all(_number(x) and math.isfinite(x) for x in value):
            fail(what)
        if (not value and not meta["allow_empty"]) or (value and n and len(value) != n):
            fail(what)
        if not all(in_bounds(x) for x in value):
            fail(f"{what}, each {bounds_text()}")
        return tuple(float(x) for x in value)
    if kind == "rows":
        w = meta["width"]
        if not isinstance(value, list) or not all(
                isinstance(r, list) and len(r) == w and all(_number(x) and math.isfinite(x) for x in r) for r in value):
            fail(f"a list of [{', '.join(['number'] * w)}] rows")
        return tuple(tuple(float(x) for x in r) for r in value)
    raise AssertionError(kind)


def _build(section_cls, where: str, section: str, table: dict):
    fields = {f.name: f for f in dataclasses.fields(section_cls)}
    values = {}
    for key, value in table.items():
        if key not in fields:
            raise ScenarioError(f"{where}: unknown key {section}.{key}{_suggest(key, fields)}")
        values[key] = _check(where, f"{section}.{key}", value, fields[key].metadata)
    return section_cls(**values)


def _criteria(where: str, table: dict) -> tuple[Criterion, ...]:
    out = []
    for metric, rule in table.items():
        if metric not in METRICS:
            raise ScenarioError(f"{where}: unknown metric expect.{metric}{_suggest(metric, METRICS)}")
        text = str(rule).strip()
        op = next((o for o in ("<=", ">=", "==", "<", ">") if text.startswith(o)), None)
        try:
            value = float(text[len(op):]) if op else math.nan
        except ValueError:
            op = None
        if op is None:
            raise ScenarioError(f"{where}: expect.{metric}: expected a criterion like \"< 0.5\", got {rule!r}")
        out.append(Criterion(metric, op, value))
    return tuple(out)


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


def load(name_or_path: str, overrides: tuple[str, ...] = ()) -> Scenario:
    """Read, override and validate a scenario. Raises ScenarioError with a one-line message."""
    source = find(name_or_path)
    where = str(source)
    try:
        raw = tomllib.loads(source.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: not valid TOML: {exc}") from None
    for text in overrides:
        section, key, value = parse_override(text)
        if section not in SECTIONS and section != "expect":
            raise ScenarioError(f"--set {text!r}: unknown section {section!r}{_suggest(section, [*SECTIONS, 'expect'])}")
        raw.setdefault(section, {})[key] = value
    description = raw.pop("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{where}: description: expected a string, got {description!r}")
    for section, table in raw.items():
        if section not in SECTIONS and section != "expect":
            raise ScenarioError(f"{where}: unknown section [{section}]{_suggest(section, [*SECTIONS, 'expect'])}")
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: {section}: expected a [{section}] table, got {table!r}")
    built = {s: _build(cls, where, s, raw.get(s, {})) for s, cls in SECTIONS.items()}
    scenario = Scenario(name=source.stem, source=where, description=description,
                        expect=_criteria(where, raw.get("expect", {})), **built)
    _cross_check(where, scenario)
    return scenario


def _whole_steps(where: str, key: str, period: float, dt: float) -> None:
    steps = period / dt
    if abs(steps - round(steps)) > 1e-6 or round(steps) < (1 if key.endswith("_hz") else 0):
        raise ScenarioError(f"{where}: {key}: expected a period that is a whole number of run.physics_dt_s "
                            f"({dt:g} s), got {period:g} s")


def _cross_check(where: str, s: Scenario) -> None:
    """Rules that relate several keys."""
    dt = s.run.physics_dt_s
    _whole_steps(where, "camera.rate_hz", 1.0 / s.camera.rate_hz, dt)
    _whole_steps(where, "controller.rate_hz", 1.0 / s.controller.rate_hz, dt)
    _whole_steps(where, "camera.latency_s", s.camera.latency_s, dt)
    _whole_steps(where, "controller.compute_delay_s", s.controller.compute_delay_s, dt)
    if s.camera.far_m <= s.camera.near_m:
        raise ScenarioError(f"{where}: camera.far_m: expected a number > camera.near_m ({s.camera.near_m:g}), "
                            f"got {s.camera.far_m:g}")
    for key, value, size in (("camera.cx", s.camera.cx, s.camera.width), ("camera.cy", s.camera.cy, s.camera.height)):
        if not 0 <= value <= size - 1:
            raise ScenarioError(f"{where}: {key}: expected a principal point inside the image (0 .. {size - 1}), "
                                f"got {value:g}")
    if s.controller.desired_px and not (0 <= s.controller.desired_px[0] <= s.camera.width - 1
                                        and 0 <= s.controller.desired_px[1] <= s.camera.height - 1):
        raise ScenarioError(f"{where}: controller.desired_px: expected a pixel inside the "
                            f"{s.camera.width}x{s.camera.height} image, got {list(s.controller.desired_px)}")
    if s.controller.intrinsics:
        fx, fy, cx, cy = s.controller.intrinsics
        if not (fx > 0 and fy > 0 and 0 <= cx <= s.camera.width - 1 and 0 <= cy <= s.camera.height - 1):
            raise ScenarioError(f"{where}: controller.intrinsics: expected [fx > 0, fy > 0, cx, cy] with the "
                                f"principal point inside the image, got {list(s.controller.intrinsics)}")
    if s.laser.origin_m == s.laser.aim_m:
        raise ScenarioError(f"{where}: laser.aim_m: expected a point other than laser.origin_m, got {list(s.laser.aim_m)}")
    if s.run.duration_s <= s.camera.latency_s:
        raise ScenarioError(f"{where}: run.duration_s: expected more than camera.latency_s ({s.camera.latency_s:g} s) "
                            f"so that a frame reaches vision, got {s.run.duration_s:g}")
    if s.vision.max_area_px < s.vision.min_area_px:
        raise ScenarioError(f"{where}: vision.max_area_px: expected an integer >= vision.min_area_px "
                            f"({s.vision.min_area_px}), got {s.vision.max_area_px}")
