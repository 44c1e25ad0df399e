"""Stopping a run cleanly: SIGINT (Ctrl-C) and SIGTERM (kill, a cluster's pre-emption) end it at
the end of the current step, and a part that raises ends it there too.

A run's loop polls a StopRequests between steps (runner.run_steps), so a signal never lands inside
PyBullet's render or half-way through a step: the metrics so far are computed on a consistent
state, the recording is closed, and the command line exits with 128 + the signal's number (130,
143), as a shell reports a process the signal ended.
"""
import contextlib
import signal
import threading

#: The signals a run stops on, and the exit status each ends the command line with.
SIGNALS = (signal.SIGINT, signal.SIGTERM)


def exit_status(signum: int) -> int:
    return 128 + signum


class StopRequests:
    """While entered, SIGINT and SIGTERM are requests to stop (their default actions suspended);
    the first one received is `signal` (its name in `name`). Calling it says whether a stop is
    asked: the predicate a loop polls. Outside the main thread (where Python cannot take signals)
    it installs nothing and never asks to stop. A second Ctrl-C while stopping is the same request
    (the step ends within milliseconds to seconds; kill -9 is there for a hung native call)."""

    def __init__(self):
        self.signal: int | None = None
        self._saved: dict = {}

    @property
    def name(self) -> str | None:
        return None if self.signal is None else signal.Signals(self.signal).name

    def _take(self, signum, _frame) -> None:
        if self.signal is None:
            self.signal = signum

    def __call__(self) -> bool:
        return self.signal is not None

    def __enter__(self) -> "StopRequests":
        if threading.current_thread() is threading.main_thread():
            self._saved = {s: signal.signal(s, self._take) for s in SIGNALS}
        return self

    def __exit__(self, *_exc) -> None:
        for s, handler in self._saved.items():
            signal.signal(s, handler)
        self._saved = {}


class BrokenContract(Exception):
    """A part broke its interface (parts.py) in a way the loop checks, as a controller's command
    of the wrong length: its message says how, and no traceback of surgisim's is worth showing."""


class PartFailure(Exception):
    """A part of a run (its controller, perception or an observer: parts.py) raised, as it was
    built (t None) or at simulated time t, which ended the run. `part` names it (role and import
    path), `__cause__` is the part's own exception with its traceback, and `metrics` holds the
    metrics up to the failure (None where there are none or they could not be computed)."""

    def __init__(self, role: str, part, t: float | None):
        cls = part if isinstance(part, type) else type(part)
        self.role, self.t = role, t
        self.part = f"{role} {cls.__module__}:{cls.__qualname__}"
        self.metrics: dict | None = None
        super().__init__(f"the {self.part} raised " + ("as it was built" if t is None else f"at t = {t:.4g} s"))


@contextlib.contextmanager
def building(role: str, cls: type):
    """Blame what building a part of class cls raises on it (PartFailure, t None)."""
    try:
        yield
    except Exception as exc:
        raise PartFailure(role, cls, None) from exc


class Interrupted(Exception):
    """A signal (its number in `signal`) ended a sweep early: the rows so far are written, the
    interrupted ones marked so."""

    def __init__(self, signum: int):
        self.signal = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
