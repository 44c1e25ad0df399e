"""The sweep's speed-up and Ray's cost per run (BENCHMARKS.md, "Sweeps"): the same 10-run
laparoscope_centering sweep (seeds 0-9, --duration 1 by default) with 1 worker process, with 2,
and as Ray tasks on a local Ray of 2 CPUs started beforehand (its start-up timed apart), twice: the
second sweep finds Ray's worker processes started, surgisim imported (Ray keeps them for the job).

  python scripts/bench_sweep.py [--runs 10] [--duration 1] [--no-ray] [--output sweep-bench.json]

throughput = runs / the sweep's wall time (spawning the workers included); overhead per run =
wall time x workers / runs - the runs' mean wall_s (what a run costs beyond itself: starting and
feeding workers, the idle tail), per backend. The load averages before and after say what else
ran on the machine, and each phase's busy cores (the whole machine's, and those of processes
other than this one and its workers; on a virtual machine, the cores its host took away).
"""
import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import psutil

from surgisim.sweep import sweep
from surgisim.sweep.runs import THREAD_ENV


def busy_s() -> float:
    """CPU seconds the whole machine has spent busy since boot (all processes, all cores)."""
    t = psutil.cpu_times()
    return t.user + t.nice + t.system + getattr(t, "irq", 0) + getattr(t, "softirq", 0)


def ours_s() -> float:
    """CPU seconds of this process and its finished children (the pool's workers once joined)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed(out: Path, runs: int, duration: float, workers: int, ray=None) -> dict:
    busy, ours, steal, start = busy_s(), ours_s(), psutil.cpu_times().steal, time.perf_counter()
    rows = sweep("laparoscope_centering", seeds=range(runs), duration=duration, out=out, workers=workers, ray=ray)
    wall = time.perf_counter() - start
    busy, ours, steal = busy_s() - busy, ours_s() - ours, psutil.cpu_times().steal - steal
    assert all(r["status"] != "error" for r in rows), [r["error"] for r in rows]
    mean_run = statistics.mean(r["wall_s"] for r in rows)
    return {"workers": workers, "backend": "ray" if ray else "processes", "wall_s": wall, "runs_per_s": runs / wall,
            "mean_run_wall_s": mean_run, "overhead_per_run_s": wall * workers / runs - mean_run,
            # the machine's busy cores over the sweep; for the local backend also what other processes
            # used (Ray's own processes are not this process's joined children: all of Ray counts as other)
            "machine_busy_cores": busy / wall, "other_processes_cores": (busy - ours) / wall,
            "stolen_cores": steal / wall,     # a virtual machine's cores that its host gave to others
            "rows": [{k: r[k] for k in ("seed", "wall_s", "final_error_px")} for r in rows]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--output", default="sweep-bench.json")
    args = parser.parse_args(argv)
    result = {"load_before": os.getloadavg(), "cores": os.cpu_count(), "runs": args.runs, "duration_s": args.duration}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        result["one_worker"] = timed(tmp / "w1", args.runs, args.duration, 1)
        result["two_workers"] = timed(tmp / "w2", args.runs, args.duration, 2)
        result["speedup"] = result["two_workers"]["runs_per_s"] / result["one_worker"]["runs_per_s"]
        if not args.no_ray:
            import ray

            start = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR",
                     runtime_env={"env_vars": THREAD_ENV})
            result["ray_start_s"] = time.perf_counter() - start
            try:
                result["ray"] = timed(tmp / "ray", args.runs, args.duration, 2, ray="local")
                result["ray_warm"] = timed(tmp / "ray_warm", args.runs, args.duration, 2, ray="local")
            finally:
                ray.shutdown()
            result["ray_extra_per_run_s"] = (result["ray"]["overhead_per_run_s"]
                                             - result["two_workers"]["overhead_per_run_s"])
    result["load_after"] = os.getloadavg()
    Path(args.output).write_text(json.dumps(result, indent=2) + "\n")
    summary = {k: v for k, v in result.items() if not isinstance(v, dict)}
    for k in ("one_worker", "two_workers", "ray", "ray_warm"):
        if k in result:
            summary[k] = {m: round(v, 3) for m, v in result[k].items() if isinstance(v, float)}
    print(json.dumps(summary, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
