"""The Ray backend: one Ray core task per run, on a local Ray instance or an existing cluster.

address "local" starts a Ray instance on this machine with `workers` CPUs (stopped at the end);
any other address is given to ray.init(address=...): "auto" (the cluster this machine belongs
to), "HOST:6379", "ray://HOST:10001". A Ray already initialized by the caller is used as it is.
Each task takes one CPU and runs runs.one_run, which every node imports from its own surgisim
(the cluster's nodes need surgisim installed, and a scenario given as a path must exist at that
path on them). A task whose worker dies is retried by Ray (its default, for a lost node); one
that fails for good is a row with Ray's error. Ray is imported here and only here: it is an
optional extra.
"""
from collections.abc import Callable

from surgisim.errors import ScenarioError
from surgisim.sweep.processes import POLL_S
from surgisim.sweep.runs import THREAD_ENV, error_result, error_text, interrupted_result, one_run

INSTALL = "pip install 'surgisim[ray]'"


def import_ray():
    """The ray module, or a one-line error telling how to install it."""
    try:
        import ray
    except ImportError:
        ray = None
    if not hasattr(ray, "remote"):   # None, or a folder named ray on the path (Ray's own /tmp/ray), not Ray
        raise ScenarioError(f"--ray: Ray is not installed here: {INSTALL}")
    return ray


def run_ray(jobs: list, address: str, workers: int, done: Callable[[object, dict], None], stop=None) -> None:
    """Run each (job, scenario, overrides) of jobs as a Ray task; done(job, result) as each
    finishes, in this process. Once stop() asks to end, the tasks not finished are cancelled (a
    task's run then ends at its step, or before it started): their rows are interrupted."""
    ray = import_ray()
    started = not ray.is_initialized()
    if started:
        options = {"num_cpus": workers} if address == "local" else {}
        try:
            ray.init(address=address, runtime_env={"env_vars": THREAD_ENV}, include_dashboard=False,
                     log_to_driver=False, logging_level="ERROR", **options)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise ScenarioError(f"--ray {address}: cannot start or reach Ray: {error_text(exc)}") from None
    try:
        task = ray.remote(num_cpus=1)(one_run)
        pending = {task.remote(scenario, overrides): job for job, scenario, overrides in jobs}
        cancelled = False
        while pending:
            if stop is not None and stop() and not cancelled:
                for ref in pending:
                    ray.cancel(ref)
                cancelled = True
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
            for ref in ready:
                job = pending.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.TaskCancelledError:
                    result = interrupted_result()
                except ray.exceptions.RayError as exc:
                    result = interrupted_result() if cancelled else error_result(error_text(exc))
                done(job, result)
    finally:
        if started:
            ray.shutdown()
