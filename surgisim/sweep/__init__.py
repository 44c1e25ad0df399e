"""Experiments over many runs: a scenario over the product of a grid of overrides and seeds, each
run in a process of its own (one PyBullet client each), the machine's cores at once, or as Ray
tasks on a cluster; a table of every run and a summary per condition (docs/sweep.md).

    from surgisim.sweep import sweep
    rows = sweep("laparoscope_centering", seeds="0:20", grid={"controller.gain": [1, 2, 4]}, out="sweeps/gain")

is `surgisim sweep laparoscope_centering --seeds 0:20 --grid controller.gain=1,2,4 --out sweeps/gain`.
A run's metrics depend on its scenario, overrides and seed alone: a row for seed 3 has the metrics
of `surgisim run ... --seed 3` (wall time aside), whichever worker or backend ran it.

  conditions  the grid, the seeds, the runs, and every condition's scenario validated up front
  runs        one run, as a worker executes it
  processes   the local backend (a pool of spawned processes)
  ray_tasks   the Ray backend (imported only with ray=...)
  table       the rows on disk: results.csv, results.parquet
  summary     per condition: pass rate, median [p10, p90]; summary.md and summary.png
  progress    the progress line
"""
import os
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path

from surgisim.errors import ScenarioError
from surgisim.interrupt import Interrupted, StopRequests
from surgisim.scenario import _suggest
from surgisim.sweep.conditions import Plan, label, parse_grid, parse_seeds, plan
from surgisim.sweep.table import Table

__all__ = ["sweep", "execute", "plan", "Plan", "parse_grid", "parse_seeds", "label"]


def sweep(scenario: str, *, out: str | Path, seeds: Iterable[int] | str | None = None,
          grid: Mapping[str, Iterable] | None = None, overrides: Iterable[str] = (), duration: float | None = None,
          workers: int | None = None, report: Iterable[str] = (), resume: bool = False, ray: str | None = None,
          progress: bool = False) -> list[dict]:
    """Run the sweep; its rows (one per run, in the grid's then the seeds' order) as results.csv
    holds them: the grid's values (TOML texts), seed, status, failed, error, wall_s, the metrics.
    grid maps a key to its values (Python values or TOML texts: 2.5, "'feedback'"); seeds as
    "0:20" or ints (default: the scenario's run.seed); overrides as --set takes them; ray None
    (local processes), "local" (a local Ray) or a cluster's address. Raises ScenarioError (one
    line) for a mistake in any of them before any run starts."""
    return execute(plan(scenario, grid, seeds, overrides, duration), out, workers=workers, report=report,
                   resume=resume, ray=ray, progress=progress)


def execute(plan: Plan, out: str | Path, *, workers: int | None = None, report: Iterable[str] = (),
            resume: bool = False, ray: str | None = None, progress: bool = False) -> list[dict]:
    """Run a validated plan's runs (with resume, those results.csv lacks) with `workers` at once
    (default: the machine's cores), write the table and the summary into out; the plan's rows.
    SIGINT or SIGTERM stops it (interrupt.Interrupted) once the runs in flight have stopped at
    their step and their rows, marked interrupted, are written; no summary then."""
    report = list(dict.fromkeys(report))
    for metric in report:
        if metric not in plan.metrics:
            raise ScenarioError(f"--report {metric}: unknown metric{_suggest(metric, plan.metrics)}")
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers < 1:
        raise ScenarioError(f"--workers {workers}: expected 1 or more")
    if ray is not None:
        from surgisim.sweep.ray_tasks import import_ray

        import_ray()     # not installed: said before the folder is made
    keys = [k for k, _ in plan.grid]
    spec = {"scenario": plan.scenario, "overrides": list(plan.overrides),
            "grid": {k: list(v) for k, v in plan.grid}, "seeds": list(plan.seeds)}
    table = Table(Path(out), keys, plan.metrics, spec, resume)

    def key(job) -> tuple:
        return tuple(v for _, v in job.condition), job.seed

    todo = [(job, plan.scenario, plan.overrides_of(job)) for job in plan.jobs if key(job) not in table.rows]
    bar = None
    if progress:
        from surgisim.sweep.progress import Progress

        where = f"Ray ({ray})" if ray is not None else f"{workers} worker process(es)"
        print(f"{plan.scenario}: {len(plan.conditions)} condition(s) x {len(plan.seeds)} seed(s) = {len(plan.jobs)} "
              f"run(s), {len(plan.jobs) - len(todo)} already in {out}, {len(todo)} to run on {where}", file=sys.stderr)
        bar = Progress(sys.stderr, len(plan.jobs), [table.rows[key(j)] for j in plan.jobs if key(j) in table.rows])

    def done(job, result: dict) -> None:
        row = dict(job.condition) | {"seed": job.seed} | {k: result[k] for k in ("status", "failed", "error", "wall_s")}
        stored = table.add(row | result["metrics"])
        if bar is not None:
            bar.update(stored)

    try:
        with StopRequests() as stop:
            if todo and ray is None:
                from surgisim.sweep.processes import run_local

                run_local(todo, workers, done, stop)
            elif todo:
                from surgisim.sweep.ray_tasks import run_ray

                run_ray(todo, ray, workers, done, stop)
    finally:
        table.close()
    if stop():
        raise Interrupted(stop.signal)
    rows = [table.rows[key(j)] for j in plan.jobs if key(j) in table.rows]
    write_summary(plan, rows, Path(out), report)
    return rows


def write_summary(plan: Plan, rows: list[dict], out: Path, report: list[str]) -> None:
    """summary.md and summary.png in out: the [expect]'s metrics, then the reported ones."""
    from surgisim.sweep import summary

    metrics = summary.summarized(plan, report)
    (out / "summary.md").write_text(summary.markdown(plan, rows, metrics))
    if not summary.plot(plan, rows, metrics, out / "summary.png"):
        (out / "summary.png").unlink(missing_ok=True)
