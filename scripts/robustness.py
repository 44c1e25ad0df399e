"""Acceptance over seeds and conditions (`make robustness`; ROBUSTNESS.md): each run in its own
process (one PyBullet client each), the machine's cores in parallel. Every run's metrics and
[expect] outcome go to robustness/STUDY.jsonl as it finishes; a summary per condition (runs,
[expect] pass rate, median / p10 / p90 of the reported metrics) is printed and written to
robustness/summary.md.

  python scripts/robustness.py [STUDY ...] [--seeds 0:10] [--workers N]

A study is a scenario, a grid of --set overrides (their product), seeds, and the metrics to
report. Until `surgisim sweep` exists (its own issue), this script is the sweep.
"""
import argparse
import itertools
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "robustness"

HEART_METRICS = ("residual_ratio", "residual_ratio_whole", "residual_offset_mm", "freq_error_ratio",
                 "time_unlocked_s", "recovery_beats", "step_residual_ratio")
STUDIES = {
    # issue 12's acceptance: heart over rates x breathing x seeds, predictive and feedback alone
    "heart": dict(scenario="heart_tracking", seeds=range(3), metrics=HEART_METRICS + ("rms_disturbance_mm",),
                  grid={"motion.heart_hz": [1.0, 1.3, 1.6, 1.9], "motion.breathing_hz": [0.2, 0.3]}),
    "heart_feedback": dict(scenario="heart_tracking", seeds=range(3), metrics=("residual_ratio", "residual_ratio_whole"),
                           grid={"motion.heart_hz": [1.0, 1.3, 1.6, 1.9], "motion.breathing_hz": [0.3]},
                           fixed=("controller.mode='feedback'", "run.duration_s=16")),
    "breathing": dict(scenario="breathing_laparoscope", seeds=range(5),
                      metrics=("residual_ratio", "residual_ratio_whole", "residual_offset_px", "freq_error_ratio"),
                      grid={"motion.breathing_hz": [0.15, 0.25, 0.35, 0.45], "controller.mode": ["'predictive'", "'feedback'"]}),
    "endoscope": dict(scenario="endoscope_breathing", seeds=range(10),
                      metrics=("residual_ratio", "residual_ratio_whole", "periods_to_converge")),
}
STUDIES["heart_tracking"] = dict(scenario="heart_tracking", seeds=range(10), metrics=HEART_METRICS)
for name in ("laparoscope_centering", "krupa_retrieval", "uncalibrated_reach", "alignment_task", "berry_navigation"):
    STUDIES[name] = dict(scenario=name, seeds=range(10), metrics=())
STUDIES["breathing_seeds"] = dict(scenario="breathing_laparoscope", seeds=range(10), metrics=("residual_ratio",))


def one_run(scenario: str, overrides: tuple, seed: int) -> dict:
    """Metrics and [expect] outcome of one run (in a worker process)."""
    from surgisim.errors import ScenarioError
    from surgisim.scenario import load
    from surgisim.tasks import make_simulation

    start = time.perf_counter()
    row = {"scenario": scenario, "overrides": list(overrides), "seed": seed}
    try:
        sc = load(scenario, overrides + (f"run.seed={seed}",))
        sim = make_simulation(sc)
        try:
            metrics = sim.run()
        finally:
            sim.close()
        failed = [str(c) for c in sc.expect if not c.holds(metrics)]
        row.update(metrics=metrics, passed=not failed, failed=failed)
    except (ScenarioError, Exception) as exc:   # a run that raises is a row with its error
        row.update(error=f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}", passed=False)
    row["wall_s"] = time.perf_counter() - start
    return row


def conditions(study: dict) -> list[tuple]:
    keys = list(study.get("grid", {}))
    fixed = tuple(study.get("fixed", ()))
    return [fixed + tuple(f"{k}={v}" for k, v in zip(keys, values))
            for values in itertools.product(*(study["grid"][k] for k in keys))] if keys else [fixed]


def summary(name: str, study: dict, rows: list[dict]) -> list[str]:
    lines = [f"### {name} ({study['scenario']}, seeds {min(study['seeds'])}-{max(study['seeds'])})", "",
             "| condition | runs | [expect] passed | " + " | ".join(f"{m} median [p10, p90]" for m in study["metrics"]) + " |",
             "|---" * (3 + len(study["metrics"])) + "|"]
    for condition in conditions(study):
        these = [r for r in rows if tuple(r["overrides"]) == condition]
        if not these:
            continue
        cells = []
        for metric in study["metrics"]:
            v = np.array([r["metrics"].get(metric) for r in these if "metrics" in r and r["metrics"].get(metric) is not None],
                         dtype=float)
            cells.append(f"{np.median(v):.3g} [{np.percentile(v, 10):.3g}, {np.percentile(v, 90):.3g}]" if v.size else "-")
        passed = sum(r["passed"] for r in these)
        errors = sum("error" in r for r in these)
        label = " ".join(c for c in condition if c not in study.get("fixed", ())) or "as shipped"
        lines.append(f"| {label} | {len(these)} | {passed}/{len(these)}" + (f" ({errors} errors)" if errors else "")
                     + " | " + " | ".join(cells) + " |")
    failed = sorted({f for r in rows for f in r.get("failed", []) + ([r["error"]] if "error" in r else [])})
    if failed:
        lines += ["", "Failed criteria and errors seen: " + "; ".join(failed)]
    return lines + [""]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", nargs="*", default=list(STUDIES), help=f"of {', '.join(STUDIES)}")
    parser.add_argument("--seeds", help="A:B, overriding the studies' seeds")
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    args = parser.parse_args(argv)
    unknown = [s for s in args.studies if s not in STUDIES]
    if unknown:
        print(f"robustness: unknown study {unknown[0]!r}: expected one of {', '.join(STUDIES)}", file=sys.stderr)
        return 2
    OUT.mkdir(exist_ok=True)
    report = ["# Robustness summary", ""]
    for name in args.studies:
        study = dict(STUDIES[name])
        if args.seeds:
            a, b = (int(x) for x in args.seeds.split(":"))
            study["seeds"] = range(a, b)
        jobs = [(study["scenario"], c, s) for c in conditions(study) for s in study["seeds"]]
        path = OUT / f"{name}.jsonl"
        rows = []
        with path.open("w") as out, ProcessPoolExecutor(args.workers) as pool:
            futures = [pool.submit(one_run, *job) for job in jobs]
            for i, future in enumerate(as_completed(futures), 1):
                row = future.result()
                rows.append(row)
                out.write(json.dumps(row, default=lambda x: None if isinstance(x, float) and not math.isfinite(x) else str(x)) + "\n")
                out.flush()
                print(f"\r{name}: {i}/{len(jobs)} runs, {sum(not r['passed'] for r in rows)} not passing", end="",
                      file=sys.stderr, flush=True)
        print(file=sys.stderr)
        lines = summary(name, study, rows)
        print("\n".join(lines))
        report += lines
    (OUT / "summary.md").write_text("\n".join(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
