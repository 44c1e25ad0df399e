"""Command line: surgisim list | run | snapshot | bench | sweep.

  surgisim list
  surgisim run NAME|PATH [--set section.key=value]... [--record PATH | --no-record]
               [--metrics PATH] [--seed N] [--duration S]
  surgisim snapshot NAME|PATH [--at S] [--output PATH] [--set section.key=value]... [--seed N]
  surgisim bench [NAME...] [--output bench-results.json] [--duration S]
  surgisim sweep NAME|PATH --out DIR [--seeds A:B] [--grid section.key=V1,V2,...]... [--set ...]...
               [--duration S] [--workers N] [--report METRIC...] [--resume] [--ray [ADDRESS]] [--progress]

run exits 0 when every [expect] criterion holds, 1 when one fails (each is named), 2 on a user
error (one line naming the file, or the option, the key and what was expected). Ctrl-C (SIGINT)
or SIGTERM ends a run at the end of its step: the metrics so far are printed and written (marked
"interrupted"), the recording closed, exit 130 (143). A part that raises (a user's controller,
perception or observer) ends it the same way, with the part named and its traceback, exit 1.
Without --record or --no-record, each run writes a new recording,
./recordings/NAME-YYYYMMDD-HHMMSS.rrd. sweep
exits 0 when every run ran (the [expect] pass rate is its summary's), 1 when a run raised or its
process died, 2 on a user error, before any run (docs/sweep.md).

Only the scenario loader is imported up front: the tasks (PyBullet, Pinocchio), Rerun and
filterpy load once a scenario is valid and a simulation is made, so listing, help and user
errors answer at once. Output into a closed pipe (surgisim list | head -3) ends quietly, exit 141.
"""
import argparse
import contextlib
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path

from surgisim import scenario as scenario_mod
from surgisim.errors import ScenarioError
from surgisim.interrupt import Interrupted, PartFailure, StopRequests, exit_status

#: Where run writes its recording without --record: relative to the current folder.
RECORDINGS = Path("recordings")
#: The exit status of a command whose reader closed its output (128 + SIGPIPE, as the shell reports).
EXIT_BROKEN_PIPE = 141


def _progress(stream):
    width = 30
    last = [-1]

    def show(fraction: float) -> None:
        filled = int(fraction * width)
        if filled != last[0]:
            last[0] = filled
            stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {fraction * 100:5.1f}%")
            if fraction >= 1.0:
                stream.write("\n")
            stream.flush()

    return show


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else str(value)
    return str(value)


# --- scenario + options ---------------------------------------------------------------------------
def _overrides(args) -> list[tuple[str, str]]:
    """(override, the option it came from) for each --set, and --seed and --duration as run keys."""
    pairs = [(text, f"--set {text}") for text in args.set or []]
    for option, key in (("seed", "seed"), ("duration", "duration_s")):
        value = getattr(args, option, None)
        if value is not None:
            pairs.append((f"run.{key}={value}", f"--{option} {value:g}" if isinstance(value, float) else f"--{option} {value}"))
    return pairs


def _relabel(message: str, source: str, override: str, option: str) -> str:
    """A loader's message about one override, named by its option: "FILE: run.seed: expected ..."
    -> "--seed -1: expected ...", "--set 'a.b=1': unknown section ..." -> "--set a.b=1: unknown section ...".
    The key stays where the message is about another key than the one set (a cross-key rule)."""
    for prefix in (f"{source}: ", f"--set {override!r}: "):
        if message.startswith(prefix):
            message = message[len(prefix):]
            break
    key = override.partition("=")[0].strip()
    if message.startswith(f"{key}: "):
        message = message[len(key) + 2:]
    return f"{option}: {message}"


def _load(args) -> tuple:
    """The scenario with the options' overrides, and those (override, option) pairs."""
    pairs = _overrides(args)
    return _load_pairs(args.scenario, pairs), pairs


def _load_pairs(scenario: str, pairs) -> scenario_mod.Scenario:
    """The scenario with the overrides of (override, option) pairs. A mistake in an override is
    blamed on its option (the first override whose addition fails to load), one in the file on the
    file. A run key from an option other than --set (--seed, --duration) on a closed-form task (no
    [run] table) is refused."""
    try:
        return scenario_mod.load(scenario, tuple(text for text, _ in pairs))
    except ScenarioError as exc:
        error = exc
    try:
        loaded = scenario_mod.load(scenario)
    except ScenarioError:
        raise error from None      # the file itself does not load: its message, as the loader gave it
    for i, (text, option) in enumerate(pairs):
        if text.startswith("run.") and not option.startswith("--set") and "run" not in loaded.sections:
            raise ScenarioError(f"{option.split()[0]}: task {loaded.task!r} ({loaded.source}) runs in closed form, "
                                f"without a [run] table") from None
        try:
            loaded = scenario_mod.load(scenario, tuple(t for t, _ in pairs[:i + 1]))
        except ScenarioError as exc:
            raise ScenarioError(_relabel(str(exc), loaded.source, text, option)) from None
    raise error


@contextlib.contextmanager
def _blamed(source: str, pairs):
    """Errors a simulation raises about a key that an option set ("FILE: robot.q0: ...") name the option."""
    try:
        yield
    except ScenarioError as exc:
        message = str(exc)
        for text, option in reversed(pairs):
            key = text.partition("=")[0].strip()
            if message.startswith(f"{source}: {key}: "):
                raise ScenarioError(_relabel(message, source, text, option)) from None
        raise


def _new_recording(name: str) -> Path:
    """A new file recordings/NAME-YYYYMMDD-HHMMSS.rrd (then -2, -3, ...), created empty to hold its name."""
    try:
        RECORDINGS.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ScenarioError(f"{RECORDINGS}: cannot create the recordings folder ({exc.strerror}); "
                            f"give --record PATH or --no-record") from None
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for i in itertools.count(1):
        path = RECORDINGS / (f"{name}-{stamp}.rrd" if i == 1 else f"{name}-{stamp}-{i}.rrd")
        try:
            with open(path, "x"):
                return path
        except FileExistsError:
            continue
        except OSError as exc:
            raise ScenarioError(f"{path}: cannot create the recording ({exc.strerror}); "
                                f"give --record PATH or --no-record") from None


# --- commands -------------------------------------------------------------------------------------
def cmd_list(_args) -> int:
    for path in sorted(scenario_mod.scenario_dir().glob("*.toml")):
        try:
            description = scenario_mod.load(str(path)).description
        except ScenarioError as exc:
            description = f"(invalid: {exc})"
        print(f"{path.stem:28s} {description}")
    return 0


def cmd_run(args) -> int:
    sc, pairs = _load(args)
    if args.metrics and (not Path(args.metrics).parent.is_dir() or Path(args.metrics).is_dir()):
        raise ScenarioError(f"--metrics {args.metrics}: expected a file in an existing folder")
    record, reserved = None, False
    if args.record:
        record = Path(args.record)
        try:
            record.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ScenarioError(f"--record {record}: cannot create its folder ({exc.strerror})") from None
    elif not args.no_record:
        record, reserved = _new_recording(sc.name), True

    from surgisim.tasks import TASKS, make_recorder, make_simulation

    try:
        with _blamed(sc.source, pairs):
            recorder = make_recorder(sc, record) if record else None
            sim = make_simulation(sc, recorder=recorder)
    except BaseException:
        if reserved:
            record.unlink(missing_ok=True)     # no run, no recording
        raise
    changed = [text for text, option in pairs if option.startswith("--set")]   # the description is the file's
    print(f"{sc.name}: {sc.description}" + (f" (changed by --set: {', '.join(changed)})" if changed else ""),
          file=sys.stderr)
    settle = TASKS[sc.task].settle_s
    if settle is not None and sc.run.duration_s <= settle(sc):
        print(f"note: the run ends at {sc.run.duration_s:g} s, before the task's settled metrics start "
              f"({settle(sc):g} s): those metrics will be '-' and [expect] criteria on them read FAIL",
              file=sys.stderr)
    failure = None
    try:
        with _blamed(sc.source, pairs), StopRequests() as stop:
            metrics = sim.run(progress=_progress(sys.stderr) if sys.stderr.isatty() or args.progress else None,
                              stop=stop)
    except PartFailure as exc:
        failure, metrics = exc, exc.metrics
    finally:
        sim.close()   # closes its observers, the recorder with them: what was recorded is kept
    interrupted = stop.name if getattr(sim, "stopped_early", False) else None
    if interrupted:
        print(f"\ninterrupted by {interrupted} at t = {sim.t:.4g} s: the metrics so far", file=sys.stderr)
    _report(metrics, args.metrics, record, interrupted=interrupted, failed_part=failure and failure.part)
    if failure is not None:
        _show_failure(failure, recorded=record is not None)
        return 1
    if interrupted:
        print("[expect] not evaluated: the run did not reach its end", file=sys.stderr)
        return exit_status(stop.signal)
    failed = []
    for c in sc.expect:
        holds = c.holds(metrics)
        failed += [] if holds else [c]
        print(f"{'ok  ' if holds else 'FAIL'} {c}  (got {_fmt(metrics.get(c.metric))})")
    if failed:
        print(f"{len(failed)} criterion(s) failed: " + "; ".join(str(c) for c in failed), file=sys.stderr)
        return 1
    return 0


def _report(metrics: dict | None, metrics_path: str | None, record: Path | None, **marks) -> None:
    """Print the metrics and write them as JSON (with the marks that are set: interrupted, the
    failed part), and say where the recording is."""
    if metrics is not None:
        print(f"{'metric':28s} value")
        for key, value in metrics.items():
            print(f"{key:28s} {_fmt(value)}")
    if metrics_path:
        content = (metrics or {}) | {k: v for k, v in marks.items() if v}
        try:
            Path(metrics_path).write_text(json.dumps(content, indent=2) + "\n")
        except OSError as exc:
            raise ScenarioError(f"--metrics {metrics_path}: {exc.strerror}") from None
    if record:
        viewer = Path(sys.executable).parent / "rerun"
        print(f"recording: {record}  (open it with: {viewer if viewer.exists() else 'rerun'} {record})")


def _show_failure(failure, recorded: bool) -> None:
    """The part's own traceback from its first frame outside surgisim (the user's lines), then one
    line saying what happened to the run (and to its recording, if it was recorded)."""
    import traceback

    from surgisim.interrupt import BrokenContract

    cause = failure.__cause__
    kept = "the metrics so far above" if failure.metrics is not None else "no metrics could be computed"
    kept += ", the recording kept" if recorded else ""
    if isinstance(cause, BrokenContract):    # the message says it all
        print(f"surgisim: error: the {failure.part} {cause} (at t = {failure.t:.4g} s); the run stopped there: "
              f"{kept}", file=sys.stderr)
        return
    tb = cause.__traceback__
    package = str(Path(__file__).resolve().parent)
    frame = tb
    while frame is not None and str(Path(frame.tb_frame.f_code.co_filename).resolve()).startswith(package):
        frame = frame.tb_next
    traceback.print_exception(type(cause), cause, frame or tb, file=sys.stderr)
    if failure.t is None:
        print(f"surgisim: error: {failure} (its traceback above): no run", file=sys.stderr)
        return
    print(f"surgisim: error: {failure} (its traceback above); the run stopped there: {kept}", file=sys.stderr)


def cmd_snapshot(args) -> int:
    """The scope camera's newest frame exposed at or before --at (simulated s), as a PNG: the image
    vision receives (rendered, sensor noise added), whatever the task."""
    sc, pairs = _load(args)
    if "run" not in sc.sections:
        raise ScenarioError(f"snapshot: task {sc.task!r} ({sc.source}) runs in closed form: it renders no images")
    duration = sc.run.duration_s
    if not 0 <= args.at <= duration:
        raise ScenarioError(f"--at {args.at:g}: expected a time in 0 .. run.duration_s ({duration:g} s; "
                            f"--set run.duration_s=... for a later one)")
    output = Path(args.output or f"{sc.name}-{args.at:g}s.png")
    if output.suffix.lower() != ".png":
        raise ScenarioError(f"--output {output}: expected a .png file")
    if not output.parent.is_dir():
        raise ScenarioError(f"--output {output}: expected a file in an existing folder")

    import cv2

    from surgisim.tasks import make_simulation

    with _blamed(sc.source, pairs):
        sim = make_simulation(sc)
    try:
        acquisition = getattr(sim, "acquisition", None)
        if acquisition is None:
            raise ScenarioError(f"snapshot: task {sc.task!r} ({sc.source}) has no camera frames to save")
        with _blamed(sc.source, pairs):
            while sim.t <= args.at + 1e-9:      # the step about to run is at sim.t
                sim.step()
        frame = acquisition.latest
    finally:
        sim.close()
    if frame is None:
        raise ScenarioError(f"--at {args.at:g}: no frame exposed by then")
    if not cv2.imwrite(str(output), cv2.cvtColor(frame.image, cv2.COLOR_RGB2BGR)):
        raise ScenarioError(f"--output {output}: cannot write the image")
    height, width = frame.image.shape[:2]
    print(f"{output}: {sc.name}'s camera at {frame.step * sim.dt:.6g} s ({width}x{height})")
    return 0


def cmd_bench(args) -> int:
    from surgisim.bench import benchmark, write_results

    results = [benchmark(name, args.duration) for name in args.scenarios]
    write_results(results, Path(args.output))
    for r in results:
        print(json.dumps(r))
    print(f"wrote {args.output}")
    return 0


def cmd_sweep(args) -> int:
    """The scenario over the grid's conditions and the seeds (surgisim/sweep/, docs/sweep.md): exits 0
    when every run ran (whether its [expect] held is the summary's pass rate), 1 when a run raised or
    its process died (its row has the error), 2 on a user error, before any run."""
    from surgisim import sweep as sweep_mod

    grid = {}
    for text in args.grid or []:
        key, values = sweep_mod.parse_grid(text)
        if key in grid:
            raise ScenarioError(f"--grid {text}: {key} is given by another --grid too")
        grid[key] = values
    seeds = sweep_mod.parse_seeds(args.seeds) if args.seeds is not None else None
    plan = sweep_mod.plan(args.scenario, grid, seeds, args.set or (), args.duration, load=_load_pairs)
    if args.ray:
        from surgisim.sweep.ray_tasks import import_ray

        import_ray()     # not installed: one line, before anything is said or made
    try:
        rows = sweep_mod.execute(plan, args.out, workers=args.workers, report=args.report or (), resume=args.resume,
                                 ray=args.ray, progress=sys.stderr.isatty() or args.progress)
    except Interrupted as exc:
        print(f"\n{exc}: the finished runs are in {args.out}/results.csv, those stopped marked interrupted; "
              f"--resume runs the rest", file=sys.stderr)
        return exit_status(exc.signal)
    print((Path(args.out) / "summary.md").read_text(), end="")
    errors = sum(r["status"] == "error" for r in rows)
    written = ", ".join(n for n in ("results.csv", "results.parquet", "summary.md", "summary.png")
                        if (Path(args.out) / n).exists())
    print(f"wrote {args.out}/{{{written}}}", file=sys.stderr)
    if errors:
        print(f"{errors} of {len(rows)} run(s) ended in an error (see the table's error column)", file=sys.stderr)
        return 1
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse's parser, its errors one line (the usage is --help's)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (--help for the usage)\n")


def main(argv=None) -> int:
    parser = _Parser(prog="surgisim", description="Visual servoing of surgical scopes, simulated.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the scenarios in scenarios/").set_defaults(func=cmd_list)
    run = sub.add_parser("run", help="run a scenario")
    run.add_argument("scenario", help="a scenario name (scenarios/NAME.toml) or a path to a .toml file")
    run.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a scenario value")
    group = run.add_mutually_exclusive_group()
    group.add_argument("--record", metavar="PATH",
                       help="recording path (default: a new recordings/NAME-YYYYMMDD-HHMMSS.rrd in the current folder)")
    group.add_argument("--no-record", action="store_true", help="write no recording")
    run.add_argument("--metrics", metavar="PATH", help="write the metrics as JSON")
    run.add_argument("--seed", type=int, help="random seed (overrides run.seed)")
    run.add_argument("--duration", type=float, metavar="S", help="simulated seconds (overrides run.duration_s)")
    run.add_argument("--progress", action="store_true", help="show the progress bar even when not on a terminal")
    run.set_defaults(func=cmd_run)
    snap = sub.add_parser("snapshot", help="save the scope camera's frame at a simulated time as PNG")
    snap.add_argument("scenario", help="a scenario name (scenarios/NAME.toml) or a path to a .toml file")
    snap.add_argument("--at", type=float, default=0.0, metavar="S",
                      help="simulated time (default 0): the newest frame exposed at or before it")
    snap.add_argument("--output", metavar="PATH", help="PNG path (default NAME-Ss.png in the current folder)")
    snap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a scenario value")
    snap.add_argument("--seed", type=int, help="random seed (overrides run.seed)")
    snap.set_defaults(func=cmd_snapshot)
    bench = sub.add_parser("bench", help="real-time factor and loop overhead over rendering")
    bench.add_argument("scenarios", nargs="*", default=["laparoscope_centering"])
    bench.add_argument("--output", default="bench-results.json")
    bench.add_argument("--duration", type=float, metavar="S", help="simulated seconds per run (default: the scenario's)")
    bench.set_defaults(func=cmd_bench)
    sw = sub.add_parser("sweep", help="a scenario over a grid of overrides and seeds, in parallel: a table and a summary")
    sw.add_argument("scenario", help="a scenario name (scenarios/NAME.toml) or a path to a .toml file")
    sw.add_argument("--seeds", metavar="A:B", help="seeds A to B-1, or seeds and ranges separated by commas "
                                                   "(0:5,9); default: the scenario's run.seed")
    sw.add_argument("--grid", action="append", metavar="SECTION.KEY=V1,V2,...",
                    help="values of a key (TOML literals, as --set reads them; a list as [a,b]); the runs cover "
                         "the product of every --grid")
    sw.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a value in every run")
    sw.add_argument("--duration", type=float, metavar="S", help="simulated seconds (overrides run.duration_s)")
    sw.add_argument("--out", required=True, metavar="DIR",
                    help="folder of results.csv, results.parquet, summary.md, summary.png")
    sw.add_argument("--workers", type=int, metavar="N", help="runs at once (default: the machine's cores)")
    sw.add_argument("--report", nargs="+", action="extend", metavar="METRIC",
                    help="metrics to summarize besides those the scenario's [expect] names")
    sw.add_argument("--resume", action="store_true", help="complete the sweep in --out: run only its missing rows")
    sw.add_argument("--ray", nargs="?", const="local", metavar="ADDRESS",
                    help="run on Ray: a local instance, or the cluster at ADDRESS (auto, HOST:6379, ray://HOST:10001)")
    sw.add_argument("--progress", action="store_true", help="show the progress line even when not on a terminal")
    sw.set_defaults(func=cmd_sweep)
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
        sys.stdout.flush()      # a closed pipe shows here, not at exit
        return code
    except ScenarioError as exc:
        print(f"surgisim: error: {exc}", file=sys.stderr)
        return 2
    except PartFailure as exc:    # a user's part raised as it was built
        _show_failure(exc, recorded=False)
        return 1
    except KeyboardInterrupt:     # Ctrl-C outside a run's steps (loading, building the world)
        print("\ninterrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (surgisim list | head -3): the rest of the output goes nowhere, and
        # Python's flush at exit finds no broken pipe to report (docs.python.org, signal: SIGPIPE).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
