"""One run of a sweep, as a worker process (or a Ray task) executes it, and what its worker's
environment must be.

A run is `surgisim run SCENARIO --set ... --seed N` without a recording: the same loader, the same
simulation, so its metrics are those of that command (wall time aside). What it raises becomes
its result's error, one line; it never stops the sweep.
"""
import contextlib
import os
import time

#: The status of a run that a signal ended early: its row is kept, and --resume runs it again.
INTERRUPTED = "interrupted"

#: Numeric libraries at one thread in each worker: the runs use the cores, one each, and a run's
#: results never depend on how a library splits its sums. Read by OpenMP, OpenBLAS and MKL when
#: they load, so set in the environment a worker starts with (they load before any code of ours);
#: OpenCV's own thread pool is set to one thread by one_run.
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextlib.contextmanager
def pinned_threads():
    """THREAD_ENV in this process's environment while worker processes are started from it
    (they inherit it), then the environment as it was: the parent's own libraries loaded long
    before and keep their threads."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def error_text(exc: BaseException) -> str:
    """An exception as one line: a ScenarioError's own message, a part's failure with its cause
    ('the controller m:Law raised at t = 1.2 s: ZeroDivisionError: ...'), else 'Type: first line'."""
    from surgisim.errors import ScenarioError
    from surgisim.interrupt import PartFailure

    lines = str(exc).strip().splitlines()
    if isinstance(exc, PartFailure):
        return f"{exc}: {error_text(exc.__cause__)}"
    if isinstance(exc, ScenarioError) and lines:
        return lines[0]
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def error_result(message: str) -> dict:
    """The result of a run that gave none (its process died, its result was lost): the error alone."""
    return {"status": "error", "failed": "", "error": message, "metrics": {}, "wall_s": None}


def interrupted_result() -> dict:
    """The result of a run stopped before it gave one (cancelled in flight): to be run again."""
    return {"status": INTERRUPTED, "failed": "", "error": "interrupted before it reported", "metrics": {},
            "wall_s": None}


def one_run(scenario: str, overrides: tuple[str, ...]) -> dict:
    """The run's result: status ('passed', 'failed': a criterion of [expect] does not hold,
    'error', or 'interrupted': SIGINT or SIGTERM ended it early, its metrics those so far), the
    failed criteria ('; '-separated), the error, the wall time (s, loading to closing) and the
    metrics (none on an error)."""
    from surgisim.interrupt import StopRequests
    from surgisim.scenario import load
    from surgisim.tasks import make_simulation

    start = time.perf_counter()
    result = {"status": "error", "failed": "", "error": "", "metrics": {}}
    try:
        sc = load(scenario, overrides)
        sim = make_simulation(sc)
        try:
            with StopRequests() as stop:
                metrics = sim.run(stop=stop)
        finally:
            sim.close()
        if getattr(sim, "stopped_early", False):
            result.update(status=INTERRUPTED, error=f"interrupted by {stop.name} at t = {sim.t:.4g} s",
                          metrics=metrics)
        else:
            failed = [str(c) for c in sc.expect if not c.holds(metrics)]
            result.update(status="failed" if failed else "passed", failed="; ".join(failed), metrics=metrics)
    except (Exception, SystemExit) as exc:    # a run that raises is a row with its error
        result["error"] = error_text(exc)
    result["wall_s"] = time.perf_counter() - start
    return result
