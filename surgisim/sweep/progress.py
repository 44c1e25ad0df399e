"""One progress line for a whole sweep: a bar, runs done of all, how many did not pass and how
many raised, and the time left at this sweep's pace (runs finished here per second; the rows a
--resume found count as done but not toward the pace)."""
import time


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


class Progress:
    """Rewrites its line on stream at each finished run; a newline when the sweep is done."""

    def __init__(self, stream, total: int, rows: list[dict]):
        self.stream, self.total, self.start = stream, total, time.monotonic()
        self.before = len(rows)
        self.done = len(rows)
        self.failed = sum(r["status"] == "failed" for r in rows)
        self.errors = sum(r["status"] == "error" for r in rows)
        self._show()

    def update(self, row: dict) -> None:
        self.done += 1
        self.failed += row["status"] == "failed"
        self.errors += row["status"] == "error"
        self._show()

    def _show(self) -> None:
        width = 30
        filled = int(width * self.done / self.total) if self.total else width
        ran = self.done - self.before
        if self.done == self.total:
            eta = f"in {_duration(time.monotonic() - self.start)}"
        elif ran:
            eta = "ETA " + _duration((time.monotonic() - self.start) / ran * (self.total - self.done))
        else:
            eta = "ETA -"
        self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs, "
                          f"{self.failed} failed, {self.errors} errors, {eta}  ")
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()
