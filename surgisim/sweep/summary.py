"""A sweep's summary per condition: runs, the [expect] pass rate, errors, and median [p10, p90]
of each metric the [expect] names and of those asked for (--report); as Markdown (summary.md,
printed by the command) and as box plots of those metrics per condition (summary.png).

Percentiles are numpy's (linear between the order statistics), over the runs whose metric is a
finite number (a bool as 0 or 1); a metric that no run of a condition measured reads '-'.
"""
import collections
import math
from pathlib import Path

import numpy as np

from surgisim.sweep.conditions import Plan, label


def numbers(rows: list[dict], metric: str) -> np.ndarray:
    """The metric's finite numeric values over the rows."""
    values = [float(v) for r in rows if isinstance(v := r.get(metric), (int, float)) and math.isfinite(v)]
    return np.array(values, dtype=float)


def _stats(values: np.ndarray) -> str:
    if not values.size:
        return "-"
    p10, p50, p90 = np.percentile(values, [10, 50, 90])
    return f"{p50:.4g} [{p10:.4g}, {p90:.4g}]"


def summarized(plan: Plan, report: list[str]) -> list[str]:
    """The metrics a summary shows: those the [expect] names, then the reported ones."""
    return list(dict.fromkeys(plan.expected + list(report)))


def by_condition(plan: Plan, rows: list[dict]) -> dict:
    """The rows of each of the plan's conditions, in the plan's order."""
    keys = [k for k, _ in plan.grid]
    groups = {c: [] for c in plan.conditions}
    for row in rows:
        condition = tuple((k, row[k]) for k in keys)
        if condition in groups:
            groups[condition].append(row)
    return groups


def markdown(plan: Plan, rows: list[dict], metrics: list[str]) -> str:
    """summary.md: a heading, what the sweep was, and its table."""
    return f"# Sweep of {plan.scenario}\n\n{describe(plan, rows)}\n\n{table(plan, rows, metrics)}"


def describe(plan: Plan, rows: list[dict]) -> str:
    """What the sweep was, in a sentence: scenario, conditions, seeds, runs, overrides."""
    seeds = [s for s in plan.seeds if s is not None]
    what = [f"scenario `{plan.scenario}`", f"{len(plan.conditions)} condition(s)",
            f"seeds {_ranges(seeds)}" if seeds else "no seeds (closed form)", f"{len(rows)} run(s)"]
    if plan.overrides:
        what.append("overrides " + " ".join(f"`{o}`" for o in plan.overrides))
    return ", ".join(what) + "."


def table(plan: Plan, rows: list[dict], metrics: list[str]) -> str:
    """The table per condition, then the failed criteria and the errors seen, with their counts."""
    lines = ["| condition | runs | [expect] passed | errors | " + " | ".join(f"{m} median [p10, p90]" for m in metrics) + " |",
             "|---" * (4 + len(metrics)) + "|"]
    for condition, these in by_condition(plan, rows).items():
        passed = sum(r["status"] == "passed" for r in these)
        errors = sum(r["status"] == "error" for r in these)
        cells = [_stats(numbers(these, m)) for m in metrics]
        lines.append(f"| {label(condition)} | {len(these)} | {passed}/{len(these)} | {errors} | " + " | ".join(cells) + " |")
    failed = collections.Counter(f for r in rows for f in r["failed"].split("; ") if f)
    errors = collections.Counter(r["error"] for r in rows if r["status"] == "error")
    if failed:
        lines += ["", "Criteria that failed (runs): " + "; ".join(f"{c} ({n})" for c, n in failed.most_common())]
    if errors:
        lines += ["", "Errors (runs): " + "; ".join(f"{e} ({n})" for e, n in errors.most_common())]
    return "\n".join(lines) + "\n"


def _ranges(seeds: list[int]) -> str:
    """[0, 1, 2, 5] -> '0-2, 5'."""
    out, start = [], None
    for i, s in enumerate(seeds):
        start = s if start is None else start
        if i + 1 == len(seeds) or seeds[i + 1] != s + 1:
            out.append(f"{start}-{s}" if s != start else f"{s}")
            start = None
    return ", ".join(out)


def plot(plan: Plan, rows: list[dict], metrics: list[str], path: Path) -> bool:
    """Box plots of each metric per condition into path (PNG); False when no metric has a number."""
    groups = by_condition(plan, rows)
    shown = [m for m in metrics if any(numbers(these, m).size for these in groups.values())]
    if not shown:
        return False
    from matplotlib.figure import Figure     # a Figure of its own draws with Agg: no pyplot, no display

    labels = [label(c).replace(" ", "\n") for c in groups]
    fig = Figure(figsize=(max(6.0, 1.2 * len(groups) + 2), 2.6 * len(shown)))
    axes = fig.subplots(len(shown), 1, squeeze=False)
    for ax, metric in zip(axes[:, 0], shown):
        data = [numbers(these, metric) for these in groups.values()]
        positions = [i + 1 for i, d in enumerate(data) if d.size]
        ax.boxplot([d for d in data if d.size], positions=positions, widths=0.5)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        ax.set_xlim(0.5, len(labels) + 0.5)
        ax.set_title(metric, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"{plan.scenario}: {len(rows)} runs")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return True
