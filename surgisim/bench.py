"""Benchmark: the loop's cost per camera frame against rendering alone, same scene and poses, with
each renderer ([camera] renderer: tiny, PyBullet's TinyRenderer; gl, OpenGL over EGL).

render_only_ms_per_frame renders the frames the loop exposed (same resolution, same camera
poses, replayed from the run's history) and nothing else; loop_ms_per_frame is the whole
loop (physics, rendering, noise, vision, control) without recording. overhead_ratio = loop /
render-only: rendering is the floor, the goal is <= 1.25. gl_speedup = tiny's render-only
time / gl's. gl is left out, with the reason, where this process cannot make an EGL context.
tiny and gl draw in the loop's process ([camera] render_process = "loop", whatever the scenario
says); gl_own_process is the gl loop again with its frames drawn in a render process of their
own ("own"), its overhead against gl's render alone (in this process).
"""
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from surgisim import scenario as scenario_mod
from surgisim.tasks import make_simulation
from surgisim.world.gl_renderer import GLUnavailable, egl_context


def benchmark(name: str, duration: float | None = None, renderers: tuple = ("tiny", "gl")) -> dict:
    """Loop and render-alone cost of one scenario (its own duration unless given, seconds) with
    each renderer, one after the other in this process."""
    sc = scenario_mod.load(name)
    row = {"scenario": name, "resolution": f"{sc.camera.width}x{sc.camera.height}"}
    for renderer in renderers:
        if renderer == "gl":
            try:
                egl_context()
            except GLUnavailable as exc:
                row["gl"] = {"skipped": f"no EGL context: {exc}"}
                continue
        row[renderer] = _measure(scenario_mod.load(name, (f'camera.renderer="{renderer}"', 'camera.render_process="loop"')),
                                 duration)
    if "render_only_ms_per_frame" in row.get("gl", {}):
        gl_render_ms = row["gl"]["render_only_ms_per_frame"]
        own = _measure(scenario_mod.load(name, ('camera.renderer="gl"', 'camera.render_process="own"')),
                       duration, render_alone=False)
        row["gl_own_process"] = {**own, "overhead_ratio": round(own["loop_ms_per_frame"] / gl_render_ms, 3)}
        if "tiny" in row:
            row["gl_speedup"] = round(row["tiny"]["render_only_ms_per_frame"] / gl_render_ms, 2)
    return row


def _measure(sc, duration: float | None, render_alone: bool = True) -> dict:
    sim = make_simulation(sc)
    metrics = sim.run(duration)
    frames = metrics["frames"]
    out = {"frames": frames, "loop_ms_per_frame": round(1e3 * metrics["wall_time_s"] / frames, 3),
           "realtime_factor": round(metrics["realtime_factor"], 3)}
    if render_alone:
        start = time.perf_counter()
        for wMc in sim.history.wMc:
            sim.render(wMc)
        render_ms = 1e3 * (time.perf_counter() - start) / len(sim.history.wMc)
        out.update(render_only_ms_per_frame=round(render_ms, 3),
                   overhead_ratio=round(out["loop_ms_per_frame"] / render_ms, 3))
    sim.close()
    return out


def write_results(results: list, path: Path) -> None:
    machine = {"cpu": _cpu_model(), "cpus": _cpus(), "arch": platform.machine(),
               "python": platform.python_version(), "numpy": np.__version__, "gl": _gl_renderer()}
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


def _gl_renderer() -> str:
    """The OpenGL renderer and version the gl rows ran on (Mesa's llvmpipe on a CPU machine)."""
    try:
        info = egl_context().info
    except GLUnavailable as exc:
        return f"none ({exc})"
    return f"{info['GL_RENDERER']}, OpenGL {info['GL_VERSION']}, LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS')}"
