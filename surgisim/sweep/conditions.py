"""What a sweep runs: the product of the grid's conditions and the seeds, each run a scenario with
its overrides, and every condition's scenario loaded once before any run starts.

A grid key takes values as TOML literals, read like --set's (controller.gain=1,2.5,4;
controller.mode='feedback','predictive'); the values are separated by the commas outside
brackets and quotes, so that a list is written as it is in TOML:
robot.q0=[0,0,0.07,0],[0.1,0,0.07,0]. Seeds are "A:B" (A to B-1), or seeds and ranges separated
by commas ("0:5,9"). A mistake in any of them, or in any condition's scenario, is one
ScenarioError line before any run: a sweep that would fail on its 40th condition fails at once.
"""
import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from surgisim import scenario as scenario_mod
from surgisim.errors import ScenarioError

#: A condition: one value (its TOML text) for each grid key, in the grid's order.
Condition = tuple[tuple[str, str], ...]


def split_values(text: str) -> list[str]:
    """TOML literals separated by the commas outside brackets, braces and quotes."""
    values, depth, quote, start, i = [], 0, None, 0, 0
    while i < len(text):
        c = text[i]
        if quote:
            if c == "\\" and quote == '"':
                i += 1
            elif c == quote:
                quote = None
        elif c in "'\"":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            values.append(text[start:i].strip())
            start = i + 1
        i += 1
    if quote or depth:
        raise ValueError("unbalanced brackets or quotes")
    values.append(text[start:].strip())
    if not all(values):
        raise ValueError("an empty value")
    return values


def parse_grid(text: str) -> tuple[str, tuple[str, ...]]:
    """'section.key=V1,V2,...' -> (key, (V1, V2, ...)), the values' TOML texts."""
    key, eq, rhs = text.partition("=")
    key = key.strip()
    section, dot, name = key.partition(".")
    if not eq or not dot or not section or not name:
        raise ScenarioError(f"--grid {text}: expected section.key=VALUE,VALUE,...")
    try:
        values = split_values(rhs)
    except ValueError as exc:
        raise ScenarioError(f"--grid {text}: expected TOML values separated by commas "
                            f"(a list as [a,b]), got {exc}") from None
    twice = sorted({v for v in values if values.count(v) > 1})
    if twice:
        raise ScenarioError(f"--grid {text}: expected each value once, got {twice[0]} twice")
    return key, tuple(values)


def parse_seeds(text: str) -> tuple[int, ...]:
    """'0:20' -> 0 .. 19; '0:5,9' -> 0 .. 4 and 9: each seed once, in the order given."""
    seeds = []
    try:
        for item in text.split(","):
            a, colon, b = item.partition(":")
            seeds += range(int(a), int(b)) if colon else [int(a)]
            if colon and int(b) <= int(a):
                raise ValueError
    except ValueError:
        raise ScenarioError(f"--seeds {text}: expected A:B (seeds A to B-1) or seeds and ranges separated by "
                            f"commas (0:5,9)") from None
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ScenarioError(f"--seeds {text}: expected each seed once, each >= 0")
    return tuple(seeds)


def toml_text(value) -> str:
    """A Python value as the TOML literal a grid value is (1 -> '1', [0, 0.1] -> '[0, 0.1]'); a
    string is taken to be that text already ("'feedback'", or bare: feedback, as --set reads it)."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_text(v) for v in value) + "]"
    raise ScenarioError(f"grid value {value!r}: expected a number, a string, a boolean or a list")


def label(condition: Condition) -> str:
    """A condition as the overrides that make it ('controller.gain=2 robot.q0=[0,0,0.07,0]')."""
    return " ".join(f"{k}={v}" for k, v in condition) or "as given"


@dataclass(frozen=True)
class Job:
    """One run: a condition and a seed (None: a closed-form task, which draws nothing)."""

    condition: Condition
    seed: int | None


@dataclass(frozen=True)
class Plan:
    """A validated sweep: the scenario, the overrides of every run (--set, then --duration), the
    grid, the seeds, and each condition's loaded scenario (its metrics and [expect])."""

    scenario: str
    overrides: tuple[str, ...]
    grid: tuple[tuple[str, tuple[str, ...]], ...]
    seeds: tuple[int | None, ...]
    scenarios: Mapping[Condition, scenario_mod.Scenario]

    @property
    def conditions(self) -> list[Condition]:
        return list(self.scenarios)

    @property
    def jobs(self) -> list[Job]:
        return [Job(c, s) for c in self.conditions for s in self.seeds]

    def overrides_of(self, job: Job) -> tuple[str, ...]:
        """The run's overrides, as `surgisim run` would take them: --set, --duration, the grid's, --seed."""
        seed = () if job.seed is None else (f"run.seed={job.seed}",)
        return self.overrides + tuple(f"{k}={v}" for k, v in job.condition) + seed

    @property
    def metrics(self) -> list[str]:
        """Every condition's metric names (a grid over run.observers may add some), in order."""
        return list(dict.fromkeys(m for sc in self.scenarios.values() for m in sc.metrics))

    @property
    def expected(self) -> list[str]:
        """The metrics some condition's [expect] names, in order."""
        return list(dict.fromkeys(c.metric for sc in self.scenarios.values() for c in sc.expect))


def plain_load(scenario: str, pairs: Sequence[tuple[str, str]]) -> scenario_mod.Scenario:
    """scenario.load with the overrides of (override, the option it came from) pairs."""
    return scenario_mod.load(scenario, tuple(text for text, _ in pairs))


def plan(scenario: str, grid: Mapping[str, Iterable] | None = None, seeds: Iterable[int] | str | None = None,
         overrides: Iterable[str] = (), duration: float | None = None,
         load: Callable[[str, Sequence[tuple[str, str]]], scenario_mod.Scenario] = plain_load) -> Plan:
    """The sweep of a scenario (a bundled name or a .toml path) over the product of the grid's
    values (key -> values: TOML texts or Python values) and the seeds (default: the scenario's
    own run.seed; none for a closed-form task). Each condition's scenario is loaded with
    load(scenario, [(override, option)]): the command line's loader names the option at fault."""
    overrides = tuple(overrides)
    fixed = [(text, f"--set {text}") for text in overrides]
    if duration is not None:
        fixed.append((f"run.duration_s={duration!r}", f"--duration {duration:g}"))
    base = load(scenario, fixed)
    keys = {text.partition("=")[0].strip() for text in overrides} | ({"run.duration_s"} if duration is not None else set())
    pairs = [(str(key).strip(), tuple(toml_text(v) for v in values)) for key, values in (grid or {}).items()]
    for key, values in pairs:
        if key == "run.seed":
            raise ScenarioError(f"--grid {key}=...: give the seeds with --seeds")
        if key in keys:
            raise ScenarioError(f"--grid {key}=...: {key} is also set by --set or --duration")
        if not values:
            raise ScenarioError(f"--grid {key}=: expected one or more values")
    if isinstance(seeds, str):
        seeds = parse_seeds(seeds)
    if seeds is not None:
        seeds = tuple(seeds)
        if "run" not in base.sections:
            raise ScenarioError(f"--seeds: task {base.task!r} ({base.source}) runs in closed form, without a [run] table")
        if "run.seed" in keys:
            raise ScenarioError("--seeds: run.seed is also set by --set")
        if not seeds:
            raise ScenarioError("--seeds: expected one or more seeds")
    else:
        seeds = (base.run.seed,) if "run" in base.sections else (None,)
    seed_pair = [] if seeds[0] is None else [(f"run.seed={seeds[0]}", f"--seeds {seeds[0]}")]
    scenarios = {}
    for values in itertools.product(*(v for _, v in pairs)):
        condition = tuple((key, value) for (key, _), value in zip(pairs, values))
        grid_pairs = [(f"{k}={v}", f"--grid {k}={v}") for k, v in condition]
        scenarios[condition] = load(scenario, fixed + grid_pairs + seed_pair)
    return Plan(scenario=str(scenario), overrides=tuple(t for t, _ in fixed), grid=tuple(pairs), seeds=seeds,
                scenarios=scenarios)
