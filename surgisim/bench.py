"""Benchmark: the loop's cost per camera frame against rendering alone, same scene and poses.

render_only_ms_per_frame renders the frames the loop exposed (same resolution, same camera
poses, replayed from the run's history) and nothing else; loop_ms_per_frame is the whole
loop (physics, rendering, noise, vision, control) without recording. overhead_ratio = loop /
render-only: rendering is the floor, the goal is <= 1.25.
"""
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from surgisim import scenario as scenario_mod
from surgisim.tasks import make_simulation


def benchmark(name: str, duration: float | None = None) -> dict:
    """Loop and render-alone cost of one scenario (its own duration unless given, seconds)."""
    sc = scenario_mod.load(name)
    sim = make_simulation(sc)
    metrics = sim.run(duration)
    frames = metrics["frames"]
    loop_ms = 1e3 * metrics["wall_time_s"] / frames
    start = time.perf_counter()
    for wMc in sim.history.wMc:
        sim.render(wMc)
    render_ms = 1e3 * (time.perf_counter() - start) / len(sim.history.wMc)
    sim.close()
    return {
        "scenario": name,
        "resolution": f"{sc.camera.width}x{sc.camera.height}",
        "frames": frames,
        "render_only_ms_per_frame": round(render_ms, 3),
        "loop_ms_per_frame": round(loop_ms, 3),
        "overhead_ratio": round(loop_ms / render_ms, 3),
        "realtime_factor": round(metrics["realtime_factor"], 3),
    }


def write_results(results: list, path: Path) -> None:
    machine = {"cpu": _cpu_model(), "cpus": _cpus(), "arch": platform.machine(),
               "python": platform.python_version(), "numpy": np.__version__}
    path.write_text(json.dumps({"machine": machine, "results": results}, indent=2) + "\n")


def _cpus() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def _cpu_model() -> str:
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()
