"""Scenario files: TOML -> validated, frozen dataclasses (surgisim/sections.py).

A scenario has an optional top-level `task` (which tables it reads: its module's Task, surgisim/tasks/) and
`description`, its tables, a [[sequence]] of visual alignments for the tasks that read one, and
[expect]: pass criteria on metrics, e.g. final_error_px = "< 0.5" or iterations = "191 +- 3".
Every user mistake becomes one ScenarioError line naming the file, the key and what was
expected; unknown keys are rejected with the nearest valid key suggested.
"""
import copy
import dataclasses
import difflib
import functools
import math
import operator
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from surgisim import data
from surgisim.errors import ScenarioError, shown
from surgisim.fields import check_value, plain_rules, resolve
from surgisim.parts import PART_KEYS, find_class, part_class
from surgisim.sections import FAULT_METRICS
from surgisim.specification import build_sequence

__all__ = ["Scenario", "ScenarioError", "load", "from_tables", "find", "is_path", "resolve", "scenario_dir", "parse_override"]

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
    metrics: tuple = ()    # the task's metric names, in print order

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


def _with_part(section_cls, where: str, section: str, table: dict):
    """A table with a part key (parts.PART_KEYS: `law`, `perception`) reads the part's own keys too:
    its class is the table's fields plus those of the part's Params."""
    fields = {f.name: f for f in dataclasses.fields(section_cls)}
    key = next((k for k in PART_KEYS if k in fields), None)
    if key is None:
        return section_cls
    spec = check_value(where, f"{section}.{key}", table.get(key, fields[key].default), fields[key].metadata)
    part = part_class(spec, f"{section}.{key}", where)
    params = getattr(part, "Params", None)
    if params is None:
        return section_cls
    own = [f for f in dataclasses.fields(params) if f.name not in fields]
    missing = [f.name for f in own if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        raise ScenarioError(f"{where}: {section}.{key}: expected a default for every key of {spec}.Params, "
                            f"got none for {', '.join(missing)}")
    clash = [f.name for f in dataclasses.fields(params) if f.name in fields]
    if clash:
        raise ScenarioError(f"{where}: {section}.{key}: expected {spec}.Params without the task's own keys, "
                            f"got {', '.join(clash)}")
    odd = [f.name for f in own if not f.metadata and plain_rules(f.default, f.default_factory) is None]
    if odd:
        raise ScenarioError(f"{where}: {section}.{key}: expected {spec}.Params keys with a number, a string or a "
                            f"list as default, got {', '.join(odd)}")
    return _merged(section_cls, params)


@functools.cache
def _merged(section_cls, params):
    """The table's dataclass with the law's keys (the same class for the same pair)."""
    own = [f for f in dataclasses.fields(params) if f.name not in {g.name for g in dataclasses.fields(section_cls)}]
    return dataclasses.make_dataclass(
        f"{section_cls.__name__}With{params.__qualname__.split('.')[0]}",
        [(f.name, f.type, dataclasses.field(default=f.default, default_factory=f.default_factory,
                                             metadata=f.metadata or plain_rules(f.default, f.default_factory)))
         for f in own], bases=(section_cls, params), frozen=True)


def _build(section_cls, where: str, section: str, table: dict, base: Path, overridden: set):
    """A section's dataclass from its table; relative paths are looked for in base (the scenario's
    folder) or, for --set values (overridden), the current directory, then in the bundled data."""
    section_cls = _with_part(section_cls, where, section, table)
    fields = {f.name: f for f in dataclasses.fields(section_cls)}
    values = {}
    for key, value in table.items():
        if key not in fields:
            raise ScenarioError(f"{where}: unknown key {section}.{shown(key)}{_suggest(key, fields)}")
        values[key] = check_value(where, f"{section}.{key}", value, fields[key].metadata,
                                  Path.cwd() if (section, key) in overridden else base)
    return section_cls(**values)


def _criteria(where: str, table: dict, metrics: tuple) -> tuple[Criterion, ...]:
    out = []
    for metric, rule in table.items():
        if metric not in metrics:
            raise ScenarioError(f"{where}: unknown metric expect.{shown(metric)}{_suggest(metric, metrics)}")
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
        if op is None or not (math.isfinite(value) and math.isfinite(tolerance)) or tolerance < 0:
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
    return from_tables(raw, source.stem, where, source.resolve().parent, overrides)


def from_tables(tables: dict, name: str = "scenario", source: str = "<python>", base: Path | None = None,
                overrides: tuple[str, ...] = ()) -> Scenario:
    """A scenario from its tables as Python data (what a TOML file reads as: {"task": ..., "camera":
    {...}, ...}), validated like a file. source names it in errors; relative paths are looked for
    in base (the current directory by default), then in the bundled data."""
    from surgisim.tasks import TASKS   # the task modules import this one

    raw, where = copy.deepcopy(tables), source
    base = Path.cwd() if base is None else base

    task_name = raw.pop("task", "centering")
    if not isinstance(task_name, str) or task_name not in TASKS:
        raise ScenarioError(f"{where}: task: expected one of {', '.join(map(repr, TASKS))}, got {task_name!r}")
    task = TASKS[task_name]
    tables = [*task.sections, "expect"]
    description = raw.pop("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"{where}: description: expected a string, got {description!r}")
    sequence = _sequence(where, raw.pop("sequence", None), task)
    for section, table in raw.items():
        if section not in tables:
            raise ScenarioError(f"{where}: unknown section [{shown(section)}]{_suggest(section, tables)}")
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: {section}: expected a [{section}] table, got {table!r}")
    overridden = set()
    for text in overrides:     # into the file's tables, checked above to be tables
        section, key, value = parse_override(text)
        if section not in tables:
            raise ScenarioError(f"--set {text!r}: unknown section {section!r}{_suggest(section, tables)}")
        raw.setdefault(section, {})[key] = value
        overridden.add((section, key))
    built = {s: _build(cls, where, s, raw.get(s, {}), base, overridden) for s, cls in task.sections.items()}
    if sequence is not None:
        built["sequence"] = sequence
    metrics = task.metrics + tuple(
        n for spec in getattr(built.get("run"), "observers", ())
        for n in getattr(find_class(spec, "run.observers", where), "METRICS", ()) if n not in task.metrics)
    if "faults" in raw:      # a run with a [faults] table (or a --set faults.* key) reports them
        metrics += FAULT_METRICS
    scenario = Scenario(name=name, source=where, description=description, task=task_name, sections=built,
                        expect=_criteria(where, raw.get("expect", {}), metrics), metrics=metrics)
    for check in task.checks:
        check(where, scenario)
    return scenario
