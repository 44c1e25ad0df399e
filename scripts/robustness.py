"""Acceptance over seeds and conditions (`make robustness`; ROBUSTNESS.md), with surgisim sweep.

  python scripts/robustness.py [STUDY ...] [--seeds A:B] [--duration S] [--workers N] [--doc PATH]

A study is a scenario, a grid of overrides (their product), fixed overrides, seeds and the
metrics to report besides its [expect]'s. Each study is a sweep into robustness/STUDY/ (its
results.csv and .parquet, summary.md, summary.png), resumed where an earlier `make robustness`
stopped; its table (runs, [expect] pass rate, median [p10, p90]) then replaces the study's
block in ROBUSTNESS.md, between the lines <!-- robustness: STUDY --> and <!-- end STUDY -->
(appended at the end the first time), with the machine, the date and the commit. The rest of
ROBUSTNESS.md, the measured notes written by hand, is left as it is.
"""
import argparse
import datetime
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

from surgisim.errors import ScenarioError
from surgisim.sweep import execute, plan, summary

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "robustness"
DOC = ROOT / "ROBUSTNESS.md"

HEART_METRICS = ("residual_ratio", "residual_ratio_whole", "residual_offset_mm", "freq_error_ratio",
                 "time_unlocked_s", "recovery_beats", "step_residual_ratio")
STUDIES = {
    # issue 12's acceptance: heart over rates x breathing x seeds, predictive and feedback alone
    "heart": dict(scenario="heart_tracking", seeds=range(3), metrics=HEART_METRICS + ("rms_disturbance_mm", "target_error_mm"),
                  grid={"motion.heart_hz": [1.0, 1.3, 1.6, 1.9], "motion.breathing_hz": [0.2, 0.3]}),
    "heart_feedback": dict(scenario="heart_tracking", seeds=range(3), metrics=("residual_ratio", "residual_ratio_whole"),
                           grid={"motion.heart_hz": [1.0, 1.3, 1.6, 1.9], "motion.breathing_hz": [0.3]},
                           fixed=("controller.mode='feedback'", "run.duration_s=16")),
    "breathing": dict(scenario="breathing_laparoscope", seeds=range(5),
                      metrics=("residual_ratio", "residual_ratio_whole", "residual_offset_px", "freq_error_ratio"),
                      grid={"motion.breathing_hz": [0.15, 0.25, 0.35, 0.45], "controller.mode": ["'predictive'", "'feedback'"]}),
    # 0.15 Hz long enough for its settled window to hold three breaths (ramp end, 3 to settle, 3): 26 s holds 0.45
    "breathing_slow": dict(scenario="breathing_laparoscope", seeds=range(5),
                           metrics=("residual_ratio", "residual_ratio_whole", "residual_offset_px", "time_unlocked_s"),
                           grid={"motion.breathing_hz": [0.15], "controller.mode": ["'predictive'", "'feedback'"]},
                           fixed=("run.duration_s=43",)),
    # issue 16's acceptance: GPC beside the harmonic feed-forward (6 and 12 heart harmonics) and feedback alone
    "heart_gpc": dict(scenario="heart_tracking", seeds=range(3), metrics=("residual_ratio", "residual_ratio_whole",
                                                                          "residual_offset_mm", "time_unlocked_s"),
                      grid={"motion.heart_hz": [1.2, 1.6], "controller.mode": ["'predictive'", "'gpc'"],
                            "tracking.harmonics": ["[3,6]", "[3,12]"]}),
    "heart_gpc_feedback": dict(scenario="heart_tracking", seeds=range(3), metrics=("residual_ratio", "residual_ratio_whole"),
                               grid={"motion.heart_hz": [1.2, 1.6]}, fixed=("controller.mode='feedback'",)),
    "breathing_gpc": dict(scenario="breathing_laparoscope", seeds=range(3),
                          metrics=("residual_ratio", "residual_ratio_whole", "residual_offset_px"),
                          grid={"motion.breathing_hz": [0.15, 0.25, 0.35, 0.45]}, fixed=("controller.mode='gpc'",)),
    # issue 12's grid with GPC (issue 16) as the predictive law
    "heart_gpc_grid": dict(scenario="heart_tracking", seeds=range(3), metrics=HEART_METRICS,
                           grid={"motion.heart_hz": [1.0, 1.3, 1.6, 1.9], "motion.breathing_hz": [0.2, 0.3]},
                           fixed=("controller.mode='gpc'",)),
    "endoscope": dict(scenario="endoscope_breathing", seeds=range(10),
                      metrics=("residual_ratio", "residual_ratio_whole", "periods_to_converge", "backlash_estimate_error")),
}
STUDIES["heart_tracking"] = dict(scenario="heart_tracking", seeds=range(10),
                                 metrics=HEART_METRICS + ("loop_delay_s", "loop_lag_s"))
for name in ("laparoscope_centering", "krupa_retrieval", "uncalibrated_reach", "alignment_task", "berry_navigation"):
    STUDIES[name] = dict(scenario=name, seeds=range(10), metrics=())
STUDIES["breathing_seeds"] = dict(scenario="breathing_laparoscope", seeds=range(10), metrics=("residual_ratio",))
# issue 15's acceptance: the laws under calibration errors larger than the defaults
STUDIES["calibration_heart"] = dict(scenario="heart_tracking", seeds=range(5), metrics=HEART_METRICS,
                                    grid={"calibration.focal_error": [0.02]})
STUDIES["calibration_endoscope"] = dict(scenario="endoscope_breathing", seeds=range(5),
                                        metrics=("residual_ratio", "periods_to_converge", "backlash_estimate_error"),
                                        grid={"calibration.signs": ["'minus'", "'plus'"]},
                                        fixed=("calibration.backlash_error=0.3",))
STUDIES["calibration_centering"] = dict(scenario="laparoscope_centering", seeds=range(5), metrics=("final_error_px",),
                                        grid={"controller.depth_m": [0.025, 0.1]},
                                        fixed=("calibration.focal_error=0.1", "calibration.trocar_error_m=0.003"))


def machine() -> str:
    """The CPU, its cores, the memory and Python, as the benchmarks name them."""
    model = platform.processor() or platform.machine()
    try:
        cpuinfo = Path("/proc/cpuinfo").read_text()
        model = re.search(r"model name\s*:\s*(.+)", cpuinfo).group(1).strip()
        memory = int(re.search(r"MemTotal:\s*(\d+)", Path("/proc/meminfo").read_text()).group(1)) / 2**20
        model += f", {os.cpu_count()} cores, {memory:.0f} GiB"
    except (OSError, AttributeError):
        model += f", {os.cpu_count()} cores"
    return f"{model}, Python {platform.python_version()}"


def commit() -> str:
    """The checkout's commit, '+ changes' when the work tree differs (ROBUSTNESS.md, which the
    studies write, aside); 'unknown' outside git."""
    def git(*args):
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True).stdout.strip()

    head = git("rev-parse", "--short", "HEAD")
    return (head + (" + changes" if git("status", "--porcelain", "--untracked-files=no", "--", ".", f":!{DOC.name}") else "")) if head else "unknown"


def block(name: str, command: str, table: str, description: str) -> str:
    return (f"<!-- robustness: {name} -->\n### {name}\n\n`{command}` on {datetime.date.today().isoformat()}, "
            f"{machine()}, code {commit()}: {description}\n\n{table}<!-- end {name} -->")


def replace_block(doc: str, name: str, text: str) -> str:
    """doc with the study's block replaced by text, or text appended when it has none."""
    pattern = re.compile(rf"<!-- robustness: {re.escape(name)} -->.*?<!-- end {re.escape(name)} -->", re.S)
    if pattern.search(doc):
        return pattern.sub(lambda _: text, doc)
    return doc.rstrip("\n") + "\n\n" + text + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", nargs="*", default=list(STUDIES), help=f"of {', '.join(STUDIES)}")
    parser.add_argument("--seeds", help="A:B, overriding the studies' seeds")
    parser.add_argument("--duration", type=float, help="simulated seconds of every run (shorter: a trial)")
    parser.add_argument("--workers", type=int, default=os.cpu_count())
    parser.add_argument("--doc", type=Path, default=DOC, help="the Markdown file whose blocks are rewritten")
    parser.add_argument("--out", type=Path, default=OUT, help="the folder of the studies' sweeps")
    args = parser.parse_args(argv)
    unknown = [s for s in args.studies if s not in STUDIES]
    if unknown:
        print(f"robustness: unknown study {unknown[0]!r}: expected one of {', '.join(STUDIES)}", file=sys.stderr)
        return 2
    errors = 0
    for name in args.studies:
        study = STUDIES[name]
        try:
            swept = plan(study["scenario"], study.get("grid"), args.seeds or study["seeds"], study.get("fixed", ()),
                         args.duration)
            rows = execute(swept, args.out / name, workers=args.workers, report=study["metrics"],
                           resume=(args.out / name / "results.csv").exists(), progress=True)
        except ScenarioError as exc:
            print(f"robustness: {name}: {exc}", file=sys.stderr)
            return 2
        errors += sum(r["status"] == "error" for r in rows)
        command = f"python scripts/robustness.py {name}" + "".join(
            f" {flag} {value:g}" if isinstance(value, float) else f" {flag} {value}"
            for flag, value in (("--seeds", args.seeds), ("--duration", args.duration)) if value is not None)
        table = summary.table(swept, rows, summary.summarized(swept, list(study["metrics"])))
        print(f"## {name}\n\n{table}")
        args.doc.write_text(replace_block(args.doc.read_text(), name,
                                          block(name, command, table, summary.describe(swept, rows))))
    print(f"wrote {args.doc} and {args.out}/", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
