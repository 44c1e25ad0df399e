"""Memory over long runs (BENCHMARKS.md, "Long runs"): laparoscope_centering for 600 simulated
seconds and endoscope_breathing for 300, without recording, each in a fresh process; the
process's resident set size (RSS, psutil) once the simulation is built and at each checkpoint.

  python scripts/long_run.py [--centering-s 600] [--endoscope-s 300] [--checkpoint-s 60]

A scenario runs with run.duration_s set to its length (the organ's motion is drawn for it) and is
stepped from checkpoint to checkpoint (every 60 s, and its end); growth = RSS at the end - RSS at
the first checkpoint, per simulated minute.
"""
import argparse
import multiprocessing
import os
import platform
import time

import numpy as np
import psutil

from surgisim.bench import _cpu_model
from surgisim.scenario import load
from surgisim.tasks import make_simulation

MIB = 2.0**20


def measure(scenario: str, length_s: float, checkpoint_s: float) -> dict:
    """Build the scenario's simulation for length_s seconds and step it to each checkpoint: RSS
    (MiB), frames and wall time (s) there, and the run's metrics at the end."""
    process = psutil.Process()
    sim = make_simulation(load(scenario, (f"run.duration_s={length_s}",)))
    rows = [{"sim_s": 0.0, "rss_mib": process.memory_info().rss / MIB, "frames": 0, "wall_s": 0.0}]
    start = time.perf_counter()
    for t in sorted({*np.arange(checkpoint_s, length_s, checkpoint_s), length_s}):
        metrics = sim.run(t - sim.t)
        rows.append({"sim_s": sim.t, "rss_mib": process.memory_info().rss / MIB, "frames": metrics["frames"],
                     "wall_s": time.perf_counter() - start})
    sim.close()
    return {"scenario": scenario, "rows": rows, "metrics": metrics}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--centering-s", type=float, default=600.0)
    parser.add_argument("--endoscope-s", type=float, default=300.0)
    parser.add_argument("--checkpoint-s", type=float, default=60.0)
    args = parser.parse_args(argv)
    print(f"{_cpu_model()}, {psutil.cpu_count()} cores, Python {platform.python_version()}; load averages "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    spawn = multiprocessing.get_context("spawn")   # a fresh process per scenario: its RSS its own
    for scenario, length in (("laparoscope_centering", args.centering_s), ("endoscope_breathing", args.endoscope_s)):
        with spawn.Pool(1) as pool:
            result = pool.apply(measure, (scenario, length, args.checkpoint_s))
        rows = result["rows"]
        print(f"\n{scenario}: final_error_px {result['metrics'].get('final_error_px')}, "
              f"residual_ratio {result['metrics'].get('residual_ratio')}")
        print("| simulated s | frames | wall s | RSS MiB |\n|---|---|---|---|")
        for r in rows:
            print(f"| {r['sim_s']:g} | {r['frames']} | {r['wall_s']:.0f} | {r['rss_mib']:.1f} |")
        if len(rows) > 2:
            growth = rows[-1]["rss_mib"] - rows[1]["rss_mib"]
            minutes = (rows[-1]["sim_s"] - rows[1]["sim_s"]) / 60.0
            print(f"growth {rows[1]['sim_s']:g} -> {rows[-1]['sim_s']:g} s: {growth:+.1f} MiB "
                  f"({growth / minutes:+.2f} MiB per simulated minute)", flush=True)
    print(f"\nload averages at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
