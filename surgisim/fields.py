"""Typed scenario fields: a default plus the rules its value must meet, and the check itself.

Each helper returns a dataclasses.field whose metadata the loader (scenario.py) checks; the
checks produce the one-line errors ("FILE: section.key: expected ..., got ...").
"""
import math
from dataclasses import field
from pathlib import Path

import cv2

from surgisim import data
from surgisim.errors import ScenarioError, shown


def resolve(relative: str, base: Path | None = None) -> Path:
    """A path key's value as a file path: itself if absolute, else the first that exists of
    base / value (base: the scenario's folder) and the bundled data's root / value (surgisim/data.py).
    The loader stores path values resolved (absolute), so the simulation's calls need no base."""
    return data.find_file(relative, base) or data.candidates(relative, base)[-1]


def _spec(default, kind, **rules):
    if isinstance(default, list):
        value = tuple(tuple(r) if isinstance(r, list) else r for r in default)
        return field(default_factory=lambda: value, metadata={"kind": kind, **rules})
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


def rows(default, width, lo=-math.inf):
    """A list of rows, each a list of `width` numbers (each >= lo)."""
    return _spec(default, "rows", width=width, lo=lo)


def names(default):
    """A list of strings (import paths "package.module:Class")."""
    return _spec(default, "names")


def path(default):
    """A file path, absolute or relative (to the scenario's folder, then the bundled data: see
    surgisim/data.py); it must exist. A default of "" makes it optional ("": none)."""
    return _spec(default, "path", allow_empty=default == "")


def image(default):
    """An image file (PNG, JPEG) that OpenCV can read."""
    return _spec(default, "image")


def bounds(meta: dict, sep: str = " and ") -> str:
    """A field's numeric bounds in words (">= 0 and <= 1"), "" when it has none."""
    lo, hi = meta.get("lo", -math.inf), meta.get("hi", math.inf)
    parts = []
    if lo > -math.inf:
        parts.append(f"{'>' if meta.get('lo_open') else '>='} {lo:g}")
    if hi < math.inf:
        parts.append(f"<= {hi:g}")
    return sep.join(parts)


def plain_rules(default, default_factory=None) -> dict | None:
    """The rules of a field declared without these helpers (a user's `gain: float = 1.0`): any
    value of the default's type; None for a default of another type."""
    value = default_factory() if callable(default_factory) else default
    if isinstance(value, bool) or not isinstance(value, (int, float, str, tuple, list)):
        return None
    if isinstance(value, str):
        return {"kind": "choice", "options": None}
    if isinstance(value, (tuple, list)):
        return {"kind": "vector", "n": None, "allow_empty": True}
    return {"kind": "int" if isinstance(value, int) else "float"}


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _finite(x) -> bool:
    """A number that is finite as a float: not NaN, not infinite, not an integer too large for a float."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def check_value(where: str, key: str, value, meta: dict, base: Path | None = None):
    """Validate one value against its field's rules; returns the value converted (a path: the
    absolute path of the file it names, looked for in base first, then in the bundled data)."""
    kind = meta["kind"]

    def fail(expected):
        raise ScenarioError(f"{where}: {key}: expected {expected}, got {value!r}")

    def in_bounds(x):
        lo, hi = meta.get("lo", -math.inf), meta.get("hi", math.inf)
        return (x > lo if meta.get("lo_open") else x >= lo) and x <= hi

    if kind in ("float", "int"):
        what = ("an integer" if kind == "int" else "a finite number") + (f" {bounds(meta)}" if bounds(meta) else "")
        if meta.get("options"):
            what = "one of " + ", ".join(map(str, meta["options"]))
        if not _number(value) or (kind == "int" and not isinstance(value, int)) or not _finite(value) \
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
        if value == "" and meta.get("allow_empty"):
            return value
        found = data.find_file(value, base)
        if found is None:
            looked = " or ".join(shown(str(p)) for p in data.candidates(value, base))
            raise ScenarioError(f"{where}: {key}: file not found: {value!r} (looked for {looked})")
        if kind == "image" and cv2.imread(str(found), cv2.IMREAD_REDUCED_GRAYSCALE_8) is None:
            raise ScenarioError(f"{where}: {key}: expected an image file (PNG, JPEG), got {found}")
        return str(found)
    if kind == "vector":
        n = meta["n"]
        what = f"a list of {n} finite numbers" if n else "a list of finite numbers"
        if meta["allow_empty"]:
            what += " (or [])"
        if not isinstance(value, list) or not all(_number(x) and _finite(x) for x in value):
            fail(what)
        if (not value and not meta["allow_empty"]) or (value and n and len(value) != n):
            fail(what)
        if not all(in_bounds(x) for x in value):
            fail(f"{what}, each {bounds(meta)}")
        return tuple(float(x) for x in value)
    if kind == "names":
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            fail('a list of strings, e.g. ["package.module:Class"]')
        return tuple(value)
    if kind == "rows":
        w = meta["width"]
        if not isinstance(value, list) or not all(
                isinstance(r, list) and len(r) == w and all(_number(x) and _finite(x) for x in r) for r in value):
            fail(f"a list of [{', '.join(['number'] * w)}] rows")
        if not all(x >= meta.get("lo", -math.inf) for r in value for x in r):
            fail(f"a list of [{', '.join(['number'] * w)}] rows, each number {bounds(meta)}")
        return tuple(tuple(float(x) for x in r) for r in value)
    raise AssertionError(kind)
