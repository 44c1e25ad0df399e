"""Each rendered task's headline metric against the size of each calibration error, one error at
a time (the others zero), over seeds (issue 15, item 5; docs/sensitivity/).

  python scripts/sensitivity.py [SCENARIO ...] [--seeds A:B] [--workers N]

For each scenario and each error its controller believes ([calibration], docs/calibration.md)
a sweep of that key over SCALES times its default (SCALES_OF for some), the other errors set to 0, into
robustness/sensitivity/SCENARIO/KEY/, and one run per seed with every error 0 (the size 0 of
every key), into robustness/sensitivity/SCENARIO/exact/ (all resumed where they stopped); then a plot of the metric
against each error's size (every seed a dot, the median a line, the [expect] threshold dashed)
into docs/sensitivity/SCENARIO.png, and the table of medians and [expect] pass rates into the
block of docs/sensitivity/SCENARIO.md between <!-- robustness: sensitivity --> and
<!-- end sensitivity --> (the page's prose, written by hand, is left as it is).
"""
import argparse
import dataclasses
import datetime
import os
import sys
from pathlib import Path

import numpy as np

from robustness import commit, machine, replace_block
from surgisim.errors import ScenarioError
from surgisim.sections import Calibration
from surgisim.sweep import execute, plan
from surgisim.sweep.summary import numbers

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "robustness" / "sensitivity"
DOCS = ROOT / "docs" / "sensitivity"
SCALES = (0, 1, 2, 4)                   # times the key's default; 0: exact (one sweep for all keys), 1: the default
SCALES_OF = {"endoscope_breathing": (0, 1, 2, 4, 8)}   # where 4x does not reach the law's limit
DEFAULTS = {f.name: f.default for f in dataclasses.fields(Calibration) if f.name not in ("scale", "signs")}  # the errors' sizes
HOLDER = ("registration_error_m", "registration_error_deg", "trocar_error_m", "trocar_error_deg")
#: scenario: (headline metric, the errors its controller uses, seeds)
STUDIES = {
    "laparoscope_centering": ("settling_time_s", ("focal_error", "principal_point_error_px", *HOLDER,
                                                  "delay_error_periods", "lag_error"), range(3)),
    "breathing_laparoscope": ("residual_ratio", ("focal_error", "principal_point_error_px", *HOLDER,
                                                 "delay_error_periods", "lag_error", "timestamp_jitter_s"), range(3)),
    "berry_navigation": ("centre_error_max_px", ("focal_error", "principal_point_error_px"), range(5)),
    "endoscope_breathing": ("residual_ratio", ("backlash_error",), range(5)),
    "krupa_retrieval": ("depth_error_mm", ("led_error_m", "trocar_error_m", "trocar_error_deg", "tool_length_error_m"),
                        range(3)),
    "heart_tracking": ("residual_ratio_whole", ("registration_error_m", "registration_error_deg", "focal_error",
                                                "trocar_error_m", "delay_error_periods", "timestamp_jitter_s"), range(2)),
}


def sizes(scenario: str, key: str) -> list[float]:
    return [s * DEFAULTS[key] for s in SCALES_OF.get(scenario, SCALES)]


def sweep(scenario: str, metric: str, grid: dict, others: tuple, seeds, folder: Path, workers: int) -> tuple:
    swept = plan(scenario, grid, seeds, others)
    return swept, execute(swept, folder, workers=workers, report=[metric], resume=(folder / "results.csv").exists(),
                          progress=True)


def run_study(scenario: str, metric: str, keys: tuple, seeds, workers: int) -> dict:
    """{key: (plan, rows)} of the one-error-at-a-time sweeps, each key's rows with the exact runs
    (its size 0) first."""
    _, exact = sweep(scenario, metric, None, ("calibration.scale=0",), seeds, OUT / scenario / "exact", workers)
    out = {}
    for key in keys:
        others = tuple(f"calibration.{k}=0" for k in DEFAULTS if k != key)
        swept, rows = sweep(scenario, metric, {f"calibration.{key}": sizes(scenario, key)[1:]}, others, seeds,
                            OUT / scenario / key, workers)
        out[key] = swept, [r | {f"calibration.{key}": "0"} for r in exact] + rows
    return out


def at_size(rows: list[dict], key: str, size: float) -> list[dict]:
    return [r for r in rows if np.isclose(float(r[f"calibration.{key}"]), size, rtol=1e-9, atol=0.0)]


def threshold(swept, metric: str):
    """The [expect] criterion on the metric (the first condition's scenario), or None."""
    return next((c for c in next(iter(swept.scenarios.values())).expect if c.metric == metric), None)


def plot(scenario: str, metric: str, results: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(max(3.0 * min(len(results), 4), 5.0), 2.6 * ((len(results) + 3) // 4) + 0.4))
    axes = fig.subplots((len(results) + 3) // 4, min(len(results), 4), squeeze=False).ravel()
    for ax, (key, (swept, rows)) in zip(axes, results.items()):
        xs = sizes(scenario, key)
        per_size = [numbers(at_size(rows, key, x), metric) for x in xs]
        for x, values in zip(xs, per_size):
            ax.plot(np.full(values.size, x), values, "o", color="tab:blue", alpha=0.5, markersize=4)
        ax.plot(xs, [np.median(v) if v.size else np.nan for v in per_size], "-", color="tab:blue")
        criterion = threshold(swept, metric)
        if criterion is not None:
            ax.axhline(criterion.value, color="tab:red", linestyle="--", linewidth=1)
        ax.axvline(DEFAULTS[key], color="0.6", linewidth=0.8)
        ax.set_xlabel(key.replace("calibration.", ""), fontsize=8)
        ax.set_ylabel(metric, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[len(results):]:
        ax.set_visible(False)
    fig.suptitle(f"{scenario}: {metric}, one error at a time\n(dots: seeds; grey: the default size; red: [expect])",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def table(scenario: str, metric: str, results: dict) -> str:
    scales = SCALES_OF.get(scenario, SCALES)
    lines = [f"| error | {' | '.join(f'x{s}' for s in scales)} |", "|---|" + "---|" * len(scales)]
    for key, (swept, rows) in results.items():
        cells = []
        for x in sizes(scenario, key):
            these = at_size(rows, key, x)
            values = numbers(these, metric)
            passed = sum(r["status"] == "passed" for r in these)
            cells.append(f"{np.median(values):.4g} ({passed}/{len(these)})" if values.size else "-")
        lines.append(f"| `{key}` ({', '.join(f'{x:g}' for x in sizes(scenario, key))}) | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=list(STUDIES), help=f"of {', '.join(STUDIES)}")
    parser.add_argument("--seeds", help="A:B, overriding the studies' seeds")
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    args = parser.parse_args(argv)
    unknown = [s for s in args.scenarios if s not in STUDIES]
    if unknown:
        print(f"sensitivity: unknown scenario {unknown[0]!r}: expected one of {', '.join(STUDIES)}", file=sys.stderr)
        return 2
    DOCS.mkdir(parents=True, exist_ok=True)
    code = commit()                 # before the pages are written: the code the runs ran
    for scenario in args.scenarios:
        metric, keys, seeds = STUDIES[scenario]
        try:
            results = run_study(scenario, metric, keys, args.seeds or seeds, args.workers)
        except ScenarioError as exc:
            print(f"sensitivity: {scenario}: {exc}", file=sys.stderr)
            return 2
        plot(scenario, metric, results, DOCS / f"{scenario}.png")
        page = DOCS / f"{scenario}.md"
        text = page.read_text() if page.exists() else f"# Sensitivity: {scenario}\n\n![{metric}]({scenario}.png)\n"
        runs = sum(len(rows) for _, rows in results.values())
        command = f"python scripts/sensitivity.py {scenario}" + (f" --seeds {args.seeds}" if args.seeds else "")
        measured = (f"<!-- robustness: sensitivity -->\n`{command}` on {datetime.date.today().isoformat()}, "
                    f"{machine()}, code {code}: {runs} runs. Each cell: the median of `{metric}` over the "
                    f"seeds with that error alone at that size (x its default; the sizes in the first column), "
                    f"and the runs whose [expect] held.\n\n{table(scenario, metric, results)}<!-- end sensitivity -->")
        page.write_text(replace_block(text, "sensitivity", measured))
        print(f"wrote {page} and {DOCS / (scenario + '.png')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
