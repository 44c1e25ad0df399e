"""The local backend: the runs in worker processes on this machine, as many at once as workers.

Workers are started with 'spawn', not 'fork': the parent has PyBullet, OpenCV and their threads
loaded (the scenarios were validated), and a forked copy of a process with threads may hold a
lock no thread will release; a spawned worker starts a fresh interpreter with one PyBullet client
of its own. A worker runs one run at a time and then the next (its imports are paid once).

A worker that dies (a segfault in a native library, the out-of-memory killer) breaks the pool,
and every run then in flight fails with it, the guilty one among them. Each of those is rerun
alone in a process of its own: a run that dies there too is a row with its exit signal; the
others get their own results (a run's metrics depend on nothing but its scenario and seed). At
most `workers` runs are in flight, so that no queued run is lost with a broken pool.
"""
import multiprocessing
import os
import signal
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from surgisim.sweep.runs import error_result, error_text, interrupted_result, one_run, pinned_threads

#: How often (s) the parent looks whether it was asked to stop while runs are in flight.
POLL_S = 0.2


def _child(connection, scenario: str, overrides: tuple) -> None:
    connection.send(one_run(scenario, overrides))
    connection.close()


def _alone(context, scenario: str, overrides: tuple) -> dict:
    """One run in a process of its own; a process that dies is an error naming how it ended."""
    receive, send = context.Pipe(duplex=False)
    process = context.Process(target=_child, args=(send, scenario, overrides), daemon=True)
    process.start()
    send.close()
    try:
        return receive.recv()
    except EOFError:
        process.join()
        code = process.exitcode
        if code is not None and code < 0:
            how = f"signal {signal.Signals(-code).name}" if -code in signal.valid_signals() else f"signal {-code}"
        else:
            how = f"exit status {code}"
        return error_result(f"the run's process died ({how})")
    finally:
        process.join()
        receive.close()


def _ignore_interrupts() -> None:
    """A worker between runs ignores SIGINT (a terminal's Ctrl-C reaches the whole process group);
    a run takes it as a request to stop (runs.one_run), and the parent forwards it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(jobs: list, workers: int, done: Callable[[object, dict], None], stop=None) -> None:
    """Run each (job, scenario, overrides) of jobs; done(job, result) as each finishes, in this
    process (the table and the progress are the caller's). Once stop() asks to end (a signal to
    this process: interrupt.StopRequests), no run starts, the runs in flight are told to stop
    (SIGINT to the workers) and their results, interrupted, are done like the others."""
    context = multiprocessing.get_context("spawn")
    queue = list(reversed(jobs))
    told = False
    with pinned_threads():
        while queue:
            broken = []
            size = max(1, min(workers, len(queue)))
            pool = ProcessPoolExecutor(size, mp_context=context, initializer=_ignore_interrupts)
            try:
                running = {}
                while queue or running:
                    if stop is not None and stop():
                        queue.clear()
                        if not told:
                            for child in multiprocessing.active_children():
                                os.kill(child.pid, signal.SIGINT)
                            told = True
                    while queue and len(running) < size and not broken:
                        job, scenario, overrides = queue.pop()
                        running[pool.submit(one_run, scenario, overrides)] = (job, scenario, overrides)
                    if not running:
                        break
                    finished, _ = wait(running, timeout=POLL_S, return_when=FIRST_COMPLETED)
                    for future in finished:
                        item = running.pop(future)
                        try:
                            result = future.result()
                        except BrokenProcessPool:
                            broken.append(item)
                            continue
                        except Exception as exc:     # the result did not come back (pickling)
                            result = error_result(error_text(exc))
                        done(item[0], result)
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
            pool.shutdown(wait=True)
            for job, scenario, overrides in broken:
                done(job, interrupted_result() if stop is not None and stop() else _alone(context, scenario, overrides))
