"""The results table of a sweep, in its folder: one row per run, written as each run finishes.

  results.csv      the record: a line appended, flushed and synced per finished run, so a killed
                   sweep loses nothing finished; --resume reads it back and runs what is missing
  results.parquet  the same rows with their types, rewritten whole after each run (written aside,
                   then renamed: a killed sweep leaves the previous whole file)
  sweep.json       what the sweep is (scenario, overrides, grid, seeds): --resume refuses a folder
                   that another sweep made

Columns: the grid's keys (each value as its TOML text), seed, status (passed, failed, error, interrupted),
failed (the [expect] criteria that do not hold, '; '-separated), error (one line), wall_s (the
run's wall time, loading to closing) and every metric. In the CSV a metric is empty when it is
None, a string as itself, else JSON (numbers as Python writes them, so they read back exactly).
"""
import csv
import io
import json
import os
import tomllib
from pathlib import Path

from surgisim.errors import ScenarioError
from surgisim.sweep.runs import INTERRUPTED

#: The columns of every row after the grid's keys; the metrics follow.
RUN_COLUMNS = ("seed", "status", "failed", "error", "wall_s")
_TEXT = ("status", "failed", "error")


def _plain(value):
    """numpy scalars and arrays (some metrics) as Python values, for JSON."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a metric value")


def _cell(value, text: bool) -> str:
    if text:
        return str(value)
    if value is None:
        return ""
    return value if isinstance(value, str) else json.dumps(value, default=_plain)


def _value(cell: str, text: bool):
    if text:
        return cell
    if cell == "":
        return None
    try:
        return json.loads(cell)
    except ValueError:
        return cell


class Table:
    """The rows of a sweep by (condition values, seed); add() writes one as its run finishes."""

    def __init__(self, folder: Path, keys: list[str], metrics: list[str], spec: dict, resume: bool):
        self.folder = Path(folder)
        self.keys = list(keys)
        self.columns = self.keys + list(RUN_COLUMNS) + [m for m in metrics if m not in self.keys + list(RUN_COLUMNS)]
        self._text = set(self.keys) | set(_TEXT)
        self.csv = self.folder / "results.csv"
        self.parquet = self.folder / "results.parquet"
        self.rows: dict[tuple, dict] = {}
        spec_path = self.folder / "sweep.json"
        if self.csv.exists() and not resume:
            raise ScenarioError(f"--out {self.folder}: holds a sweep's results already: give --resume to complete "
                                f"it, or another --out")
        if self.csv.exists():
            self._check(spec_path, spec)
            self._read()
        else:
            try:
                self.folder.mkdir(parents=True, exist_ok=True)
                spec_path.write_text(json.dumps(spec, indent=2) + "\n")
            except OSError as exc:
                raise ScenarioError(f"--out {self.folder}: cannot write there ({exc.strerror})") from None
        self._rewrite()
        self._file = self.csv.open("a", newline="")

    def key(self, row: dict) -> tuple:
        return tuple(row[k] for k in self.keys), row["seed"]

    def _check(self, spec_path: Path, spec: dict) -> None:
        try:
            before = json.loads(spec_path.read_text())
        except (OSError, ValueError):
            raise ScenarioError(f"--resume: {spec_path}: missing or unreadable, so {self.csv} cannot be "
                                f"told to be this sweep's") from None
        for field in ("scenario", "overrides"):
            if before.get(field) != spec[field]:
                raise ScenarioError(f"--resume: {self.folder} holds a sweep with {field} {before.get(field)!r}, "
                                    f"not {spec[field]!r}: give the same, or another --out")
        if list(before.get("grid", {})) != list(spec["grid"]):
            raise ScenarioError(f"--resume: {self.folder} holds a sweep over --grid "
                                f"{', '.join(before.get('grid', {})) or 'none'}, not "
                                f"{', '.join(spec['grid']) or 'none'}: give the same keys, or another --out")

    def _read(self) -> None:
        """The rows of results.csv; a line cut short (the sweep killed as it wrote) is dropped, and
        so is an interrupted run's row (it is run again)."""
        header, rows = _rows(self.csv, self.keys)
        if header != self.columns:
            raise ScenarioError(f"--resume: {self.csv}: its columns are not this sweep's (another scenario's "
                                f"metrics?): give another --out")
        self.rows = {self.key(row): row for row in rows if row["status"] != INTERRUPTED}

    def _line(self, row: dict) -> str:
        return _csv_line([_cell(row.get(c), c in self._text) for c in self.columns])

    def _rewrite(self) -> None:
        """results.csv as the header and the rows read (dropping a cut line), results.parquet from them."""
        aside = self.csv.with_suffix(".csv.part")
        aside.write_text(_csv_line(self.columns) + "".join(map(self._line, self.rows.values())))
        os.replace(aside, self.csv)
        self._write_parquet()

    def add(self, row: dict) -> dict:
        """Write a finished run's row (the grid's values, seed, status, ..., metrics); returns it as
        the table holds it (as it reads back from the CSV)."""
        line = self._line(row)
        self._file.write(line)
        self._file.flush()
        os.fsync(self._file.fileno())
        cells = next(csv.reader([line]))
        stored = {c: _value(v, c in self._text) for c, v in zip(self.columns, cells)}
        self.rows[self.key(stored)] = stored
        self._write_parquet()
        return stored

    def _write_parquet(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        columns = {}
        for c in self.columns:
            values = [row.get(c) for row in self.rows.values()]
            if c in self.keys:
                values = [_toml(v) for v in values]
            try:
                columns[c] = pa.array(values)
            except (pa.ArrowInvalid, pa.ArrowTypeError):    # mixed types: as the CSV's text
                columns[c] = pa.array([None if v is None else _cell(v, False) for v in values], pa.string())
        aside = self.parquet.with_suffix(".parquet.part")
        pq.write_table(pa.table(columns), aside)
        os.replace(aside, self.parquet)

    def close(self) -> None:
        self._file.close()


def _rows(path: Path, keys: list[str]) -> tuple[list[str], list[dict]]:
    """The header of a results.csv and its whole rows, decoded (the grid's keys as text). A last
    line without its line end was cut as it was written: it is not a row."""
    text = set(keys) | set(_TEXT)
    with path.open(newline="") as f:
        content = f.read()
    reader = csv.reader(io.StringIO(content[:content.rfind("\n") + 1]))
    header = next(reader, [])
    return header, [{c: _value(v, c in text) for c, v in zip(header, cells)}
                    for cells in reader if len(cells) == len(header)]


def read(folder: str | Path) -> list[dict]:
    """A sweep's rows as its folder holds them (finished or not), in the order they finished."""
    folder = Path(folder)
    try:
        keys = list(json.loads((folder / "sweep.json").read_text())["grid"])
        return _rows(folder / "results.csv", keys)[1]
    except (OSError, ValueError, KeyError) as exc:
        raise ScenarioError(f"{folder}: not a sweep's folder (sweep.json, results.csv): {exc}") from None


def _csv_line(cells: list[str]) -> str:
    out = io.StringIO()
    csv.writer(out).writerow(cells)
    return out.getvalue()


def _toml(text: str):
    """A grid value's TOML text as its value (what --set reads: a bare word is a string)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
