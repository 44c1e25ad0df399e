"""The two renderers (world/scene.py, world/gl_renderer.py): a 3D point projected with K lands on
the rendered disc's centroid with both, near the image borders too; the GL image of a scenario's
scene is TinyRenderer's up to a few pixels at triangle edges, primitives included (with and
without a specular term); GL leaves out the shapes wholly outside the view, which changes no pixel;
GL renders and runs are bit-identical run after run, in one process and in two; a frame started
and read back later is the frame of the world when it started; auto falls back
to tiny where no EGL context can be made, an explicit gl there is a one-line error. The GL tests
skip, saying why, without an EGL context."""
import ctypes
import gc
import json
import math
import os
import signal
import subprocess
import sys

import cv2
import moderngl
import numpy as np
import pytest

from surgisim import ROOT
from surgisim.camera.model import Intrinsics, column_major, gl_projection, gl_view
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.scenario import load
from surgisim.runner import Loop
from surgisim.tasks import TASKS, make_simulation
from surgisim.vision.spots import bright_blobs
from surgisim.world import gl_renderer, rasterizer
from surgisim.world.scene import Lighting, Scene, pb


def renderer_or_skip(renderer: str) -> str:
    """The renderer, or skip the test where it is gl and this process has no EGL context."""
    if renderer == "gl":
        try:
            gl_renderer.egl_context()
        except gl_renderer.GLUnavailable as exc:
            pytest.skip(f"no EGL context in this process: {exc}")
    return renderer


def frame_args(sim) -> tuple:
    """Scene.render's arguments for the simulation's camera now (its lights prepared)."""
    wMc = sim.camera_pose()
    sim.prepare_exposure(wMc)
    c = sim.intrinsics
    return column_major(gl_view(wMc)), sim.projection, c.width, c.height, -wMc[:3, 2], sim.lighting


@pytest.mark.parametrize("renderer", ["tiny", "gl"])
def test_k_projection_matches_rendered_disc_centroid(renderer):
    """Discs facing the camera (their image is a circle about their centre's projection) at
    random depths, 12 px from each border and its corners, at the centre and anywhere; an
    off-centre principal point and an oblique camera. (A GL raster half a pixel off, sampling at
    pixel corners, would miss by 0.7 px.)"""
    intr = Intrinsics(fx=300.0, fy=290.0, cx=150.3, cy=126.8, width=320, height=240)
    scene = Scene(renderer_or_skip(renderer))
    disc = scene.add_marker("disc", (0.0015,), (1, 1, 1, 1))
    wMc = homogeneous(rpy_matrix([0.4, -0.3, 1.1]), [0.02, -0.01, 0.3])
    backdrop = scene.add_marker("box", (1.0, 1.0, 0.001), (0.1, 0.1, 0.1, 1))
    scene.set_pose(backdrop, wMc @ homogeneous(np.eye(3), [0, 0, 0.4]))
    view, proj = column_major(gl_view(wMc)), column_major(gl_projection(intr, 0.005, 1.0))
    rng = np.random.default_rng(0)
    grid = [(u, v) for u in (12.0, 160.0, 307.0) for v in (12.0, 120.0, 227.0)]
    targets = [(u + rng.uniform(-0.5, 0.5), v + rng.uniform(-0.5, 0.5)) for u, v in grid]
    targets += list(zip(rng.uniform(12, 307, 16), rng.uniform(12, 227, 16)))
    errors = []
    for u, v in targets:
        Z = rng.uniform(0.05, 0.12)
        cP = np.array([(u - intr.cx) / intr.fx * Z, (v - intr.cy) / intr.fy * Z, Z])
        scene.set_pose(disc, wMc @ homogeneous(rpy_matrix([np.pi, 0, 0]), cP))  # disc normal toward the camera
        img = scene.render(view, proj, intr.width, intr.height, -wMc[:3, 2], Lighting())
        (blob,) = bright_blobs(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), 128)
        errors.append(np.linalg.norm(blob.uv - intr.project(cP)))
    scene.close()
    assert max(errors[:9]) < 0.25 and max(errors) < 0.25, errors   # measured: 0.14 at the borders, 0.16 in all


@pytest.mark.parametrize("name", ["laparoscope_centering", "krupa_retrieval"])
def test_gl_image_is_tiny_renderers_up_to_edge_pixels(name, make_sim):
    """The scenario's first frame (organ, cavity, discs; krupa: the instrument's shaft, a
    cylinder, and the highlight, a box) from both renderers. Measured: mean absolute difference
    per channel 1.3e-5 (centering) and 5.6e-4 (krupa) grey levels; pixels more than 2 levels
    apart: none (centering), 0.004% (krupa: 5 at the shaft's and the discs' edges)."""
    renderer_or_skip("gl")
    sim = make_sim(name, "camera.noise_std=0")
    args = frame_args(sim)
    tiny = sim.scene.render(*args)
    gl = gl_renderer.GLRenderer(sim.scene.client, sim.scene.textures, sim.scene.meshes)
    image = gl.render(*args)
    gl.release()
    difference = np.abs(tiny.astype(int) - image.astype(int))
    assert difference.reshape(-1, 3).mean(axis=0).max() < 0.005
    assert (difference.max(axis=2) > 2).mean() < 1e-3


@pytest.mark.parametrize("lighting", [Lighting(), Lighting(0.5, 0.3, 0.4)], ids=["no specular", "specular"])
def test_primitives_are_tessellated_as_tinyrenderer_does(lighting):
    """A box, a cylinder, a capsule and a sphere in front of the camera, seen obliquely, lit as
    every scenario is (no specular term: GL's shader without it) and with one: the pixels where
    the renderers differ by more than 2 grey levels (measured: none of the 7,923 the shapes
    cover, either way; with the term, which changes 3,389 of them, one pixel differs at all)
    against the pixels the shapes cover."""
    renderer_or_skip("gl")
    scene = Scene("tiny")
    c = scene.client
    shapes = [c.createVisualShape(pb.GEOM_BOX, halfExtents=[0.004, 0.006, 0.003], rgbaColor=[0.9, 0.3, 0.2, 1]),
              c.createVisualShape(pb.GEOM_CYLINDER, radius=0.004, length=0.02, rgbaColor=[0.3, 0.8, 0.3, 1]),
              c.createVisualShape(pb.GEOM_CAPSULE, radius=0.003, length=0.012, rgbaColor=[0.3, 0.4, 0.9, 1]),
              c.createVisualShape(pb.GEOM_SPHERE, radius=0.005, rgbaColor=[0.8, 0.8, 0.2, 1])]
    for shape, x, rpy in zip(shapes, (-0.03, -0.01, 0.01, 0.03), ([0.3, 0.5, 0.2], [1.2, 0.3, 0.0], [0.4, 1.0, 0.3],
                                                                   [0.0, 0.0, 0.0])):
        c.createMultiBody(0.0, -1, shape, [x, 0.0, 0.0], pb.getQuaternionFromEuler(rpy))
    intr = Intrinsics(fx=400.0, fy=400.0, cx=159.5, cy=119.5, width=320, height=240)
    wMc = homogeneous(rpy_matrix([math.pi - 0.3, 0.0, 0.0]), [0.0, 0.03, 0.1])
    args = (column_major(gl_view(wMc)), column_major(gl_projection(intr, 0.005, 1.0)), 320, 240, -wMc[:3, 2],
            lighting)
    tiny = scene.render(*args)
    gl = gl_renderer.GLRenderer(c, scene.textures, scene.meshes)
    image = gl.render(*args)
    gl.release()
    scene.close()
    covered = (tiny != 255).any(axis=2) | (image != 255).any(axis=2)
    differ = (np.abs(tiny.astype(int) - image.astype(int)) > 2).any(axis=2)
    assert covered.sum() > 2000                      # the four shapes are in view
    assert differ.sum() <= 0.005 * covered.sum(), (differ.sum(), covered.sum())


def test_a_gl_scene_dropped_unclosed_frees_its_gl_objects():
    """moderngl frees nothing when its objects are collected: a simulation left unclosed kept
    about 2 MiB of buffers and textures alive per run (measured: 20 unclosed centering runs,
    268 to 299 MiB); the scene's finalizer releases them."""
    renderer_or_skip("gl")
    scene = Scene("gl")
    c = scene.client
    c.createMultiBody(0.0, -1, c.createVisualShape(pb.GEOM_SPHERE, radius=0.005), [0.0, 0.0, 0.1])
    intr = Intrinsics(fx=300.0, fy=300.0, cx=159.5, cy=119.5, width=320, height=240)
    wMc = homogeneous(rpy_matrix([math.pi, 0.0, 0.0]), [0.0, 0.0, 0.2])
    scene.render(column_major(gl_view(wMc)), column_major(gl_projection(intr, 0.005, 1.0)), 320, 240,
                 -wMc[:3, 2], Lighting())
    buffers = [buffer for _, shape_buffers, _ in scene._gl.rasterizer.shapes for buffer in shape_buffers]
    assert buffers and not any(isinstance(b.mglo, moderngl.InvalidObject) for b in buffers)
    del scene
    gc.collect()
    assert all(isinstance(b.mglo, moderngl.InvalidObject) for b in buffers)


def test_shapes_outside_the_view_are_left_out_and_the_image_is_unchanged(monkeypatch):
    """Boxes in view, across the left border, 2 mm beyond the right border, behind the camera and
    hidden 10 m away (as markers are): the three wholly outside are not drawn, and the image is
    the one drawn with every shape (culling off)."""
    renderer_or_skip("gl")
    intr = Intrinsics(fx=300.0, fy=300.0, cx=159.5, cy=119.5, width=320, height=240)
    scene = Scene("gl")
    half = 0.005                                          # m, the boxes' half side; 0.1 m away: 15 px
    edge = 0.1 * 160 / 300                                # the image's half width at 0.1 m
    for x, y, z in ((0.0, 0.0, 0.1), (-edge, 0.0, 0.1), (edge + 0.002 + half * math.sqrt(3), 0.0, 0.1),
                    (0.0, 0.0, -0.05), (0.0, 0.0, -10.0)):
        box = scene.add_marker("box", (2 * half, 2 * half, 2 * half), (0.8, 0.4, 0.2, 1))
        scene.set_pose(box, homogeneous(rpy_matrix([0.3, 0.4, 0.5]), [x, y, z]))
    wMc = homogeneous(np.eye(3), [0.0, 0.0, 0.0])          # looking along world z
    args = (column_major(gl_view(wMc)), column_major(gl_projection(intr, 0.005, 1.0)), 320, 240, -wMc[:3, 2],
            Lighting())
    culled = scene.render(*args)
    calls = []
    original = moderngl.VertexArray.render
    monkeypatch.setattr(moderngl.VertexArray, "render",
                        lambda self, *a, **k: (calls.append(1), original(self, *a, **k)))
    assert np.array_equal(scene.render(*args), culled)
    assert len(calls) == 2                                # in view and across the border
    monkeypatch.setattr(gl_renderer, "frustum_planes", lambda PV: np.zeros((0, 4)))   # culling off
    calls.clear()
    assert np.array_equal(scene.render(*args), culled)
    assert len(calls) == 5
    assert (culled != 255).any(axis=2)[:, :8].any() and (culled != 255).any(axis=2)[:, -8:].sum() == 0
    scene.close()


def test_gl_renders_and_runs_are_bit_identical(make_sim):
    """The same frame rendered twice, with another pose rendered in between; two short runs of
    one seed (sensor noise on): the same metrics, wall time aside."""
    renderer_or_skip("gl")
    sim = make_sim("laparoscope_centering", 'camera.renderer="gl"')
    args = frame_args(sim)
    first = sim.render(sim.camera_pose())
    sim.render(sim.camera_pose() @ homogeneous(rpy_matrix([0.1, 0.0, 0.0]), [0.0, 0.0, 0.01]))
    assert np.array_equal(first, sim.render(sim.camera_pose()))
    assert np.array_equal(first, sim.scene.render(*args))
    runs = []
    for _ in range(2):
        run = make_sim("laparoscope_centering", 'camera.renderer="gl"').run(0.6)
        runs.append({k: v for k, v in run.items() if k not in ("wall_time_s", "realtime_factor")})
    assert runs[0] == runs[1]
    assert runs[0]["frames"] > 20 and runs[0]["initial_error_px"] > 80 and runs[0]["renderer"] == "gl"


@pytest.mark.parametrize("process", ["loop", "own"])
def test_a_started_gl_frame_read_late_shows_the_world_when_started(process):
    """A frame started, then the organ and the camera moved and the next frame started, reads
    back as the frame rendered at once (its draws were taken when it started), and the next as
    its own; a frame in flight when the scene closes keeps its image; drawn in the loop's process
    and in a render process of its own. The draws are flushed by a real glFlush, not the fallback."""
    renderer_or_skip("gl")
    assert isinstance(rasterizer._CONTEXT["flush"], ctypes._CFuncPtr)
    sim = make_simulation(load("laparoscope_centering", ('camera.renderer="gl"', f'camera.render_process="{process}"')))
    try:
        wMc = sim.camera_pose()
        moved = wMc @ homogeneous(rpy_matrix([0.1, 0.0, 0.0]), [0.0, 0.0, 0.01])
        organ_moved = sim.wMo @ homogeneous(np.eye(3), [0.01, 0.0, 0.0])
        now = sim.render(wMc)
        sim.scene.set_pose(sim.organ_body, organ_moved)
        then = sim.render(moved)
        assert np.abs(now.astype(int) - then).mean() > 5          # the two worlds differ in the image
        sim.scene.set_pose(sim.organ_body, sim.wMo)
        first = sim.start_render(wMc)
        sim.scene.set_pose(sim.organ_body, organ_moved)
        second = sim.start_render(moved)
        assert np.array_equal(second(), then) and np.array_equal(first(), now)
        assert first() is first()
        last = sim.start_render(moved)
    finally:
        sim.close()
    assert np.array_equal(last(), then)


def test_llvmpipe_rasterizes_in_the_calling_thread():
    """No rasterizer thread of llvmpipe's in a process that renders with gl (gl_renderer's
    docstring: Mesa 22.3's freed a fence it still held, and the process died later)."""
    renderer_or_skip("gl")
    scene = Scene("gl")
    scene.add_marker("ball", (0.01,), (1, 1, 1, 1))
    scene.render([1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, -0.5, 1.0],
                 column_major(gl_projection(Intrinsics(100.0, 100.0, 31.5, 23.5, 64, 48), 0.01, 2.0)),
                 64, 48, np.array([0.0, 0.0, 1.0]), Lighting())
    names = [open(f"/proc/self/task/{t}/comm").read().strip() for t in os.listdir("/proc/self/task")]
    scene.close()
    assert not [n for n in names if n.startswith("llvmpipe")], names


def test_gl_runs_in_two_processes_give_the_same_metrics(tmp_path):
    """Two `surgisim run` processes at once, 0.3 s of heart_tracking with gl (150 exposures, sensor
    noise on, spots and LEDs blinking, markers hidden and shown; blink detection and the stages
    act on every image): the same metrics JSON, wall time aside."""
    renderer_or_skip("gl")
    command = [sys.executable, "-m", "surgisim.cli", "run", "heart_tracking", "--no-record", "--duration", "0.3",
               "--set", 'camera.renderer="gl"', "--metrics"]
    runs = [subprocess.Popen(command + [str(tmp_path / f"{k}.json")], cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True) for k in range(2)]
    for run in runs:
        _, err = run.communicate(timeout=600)                    # guards a hang
        assert run.returncode == 1, err                          # 0.3 s: the [expect] fails, the run does not
    metrics = [{k: v for k, v in json.loads((tmp_path / f"{k}.json").read_text()).items()
                if k not in ("wall_time_s", "realtime_factor")} for k in range(2)]
    assert metrics[0] == metrics[1]
    assert metrics[0]["renderer"] == "gl" and metrics[0]["frames"] == 149   # of 150 exposed: one in transit
    assert metrics[0]["detection_recall"] > 0.5 and metrics[0]["final_error_px"] is not None


def _heart_run(process: str, kill_at_s: float | None = None):
    """1 s of heart_tracking with gl drawn in process ("loop" or "own"), the render process killed
    at kill_at_s if given: the metrics (wall time aside) and the last frame's image."""
    sim = make_simulation(load("heart_tracking", ('camera.renderer="gl"', f'camera.render_process="{process}"')))
    try:
        if kill_at_s is not None:
            sim.run(kill_at_s)
            os.kill(sim.scene._gl.rasterizer.process.pid, signal.SIGKILL)
        metrics = sim.run(1.0 - (kill_at_s or 0.0))
        image = sim.render(sim.history.wMc[-1])
    finally:
        sim.close()
    return {k: v for k, v in metrics.items() if k not in ("wall_time_s", "realtime_factor")}, image


def test_a_render_process_of_its_own_draws_the_same_frames_and_its_death_loses_none(capfd):
    """heart_tracking (500 frames: the organ beating, spots and LEDs blinking, the instrument
    moving) drawn in the loop's process, in a render process of its own, and in one killed half
    way (SIGKILL, a frame in flight): the same metrics to the bit and the same last image; the
    death said in one line, the frames drawn in the loop's process after it."""
    renderer_or_skip("gl")
    here, image = _heart_run("loop")
    assert here["frames"] > 400 and here["detection_recall"] > 0.5
    capfd.readouterr()
    own, own_image = _heart_run("own")
    assert own == here and np.array_equal(own_image, image) and "render process" not in capfd.readouterr().err
    killed, killed_image = _heart_run("own", kill_at_s=0.5)
    assert killed == here and np.array_equal(killed_image, image)
    said = [line for line in capfd.readouterr().err.splitlines() if "render process" in line]
    assert len(said) == 1 and "exit status -9" in said[0] and "drawn in this process" in said[0], said


def test_every_rendered_task_reports_the_renderer_it_used(make_sim):
    """The metric renderer: declared by the eight tasks that render (Loop's) and by no other; a run
    with the default reports auto's choice (gl where EGL works, tiny otherwise: the tests below)."""
    rendered = [name for name, task in TASKS.items() if issubclass(task.simulation, Loop)]
    assert len(rendered) == 8
    assert all("renderer" in TASKS[name].metrics for name in rendered)
    assert not any("renderer" in task.metrics for name, task in TASKS.items() if name not in rendered)
    assert make_sim("laparoscope_centering").run(0.04)["renderer"] == gl_renderer.resolve("auto")


def test_the_environment_forces_what_auto_resolves_to_and_nothing_else(make_sim, monkeypatch, capsys):
    """SURGISIM_RENDERER=tiny: a scenario left at auto renders with tiny, one naming gl keeps gl; a
    value that is neither is a one-line error naming the variable, from `surgisim run` too."""
    monkeypatch.setenv("SURGISIM_RENDERER", "tiny")
    monkeypatch.setattr(gl_renderer, "_RESOLVED", {})
    assert make_sim("laparoscope_centering").run(0.04)["renderer"] == "tiny"
    assert capsys.readouterr().err == "surgisim: renderer tiny (SURGISIM_RENDERER=tiny)\n"   # said once
    assert gl_renderer.resolve("gl") == "gl"
    monkeypatch.setenv("SURGISIM_RENDERER", "vulkan")
    from surgisim.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"^SURGISIM_RENDERER: expected gl or tiny \(or unset\), got 'vulkan'$"):
        Scene("auto")
    from surgisim.cli import main

    assert main(["run", "laparoscope_centering", "--duration", "0.04", "--no-record"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.endswith("SURGISIM_RENDERER: expected gl or tiny (or unset), got 'vulkan'"), err


def test_auto_falls_back_to_tiny_without_egl_and_gl_is_a_one_line_error(monkeypatch, capsys):
    """As on a machine without libEGL: the process's context attempt recorded as failed (and no
    SURGISIM_RENDERER to decide for auto)."""
    monkeypatch.delenv("SURGISIM_RENDERER", raising=False)
    monkeypatch.setattr(rasterizer, "_CONTEXT", {"error": "OSError: libEGL.so.1: cannot open shared object file"})
    monkeypatch.setattr(gl_renderer, "_RESOLVED", {})
    scene = Scene("auto")
    assert scene.renderer == "tiny"
    scene.close()
    assert capsys.readouterr().err == ("surgisim: renderer tiny (no EGL context: OSError: libEGL.so.1: cannot open "
                                       "shared object file)\n")
    assert Scene("auto").renderer == "tiny" and capsys.readouterr().err == ""    # said once per process
    sim = make_simulation(load("laparoscope_centering", ('camera.renderer="auto"',)))
    assert sim.run(0.04)["renderer"] == "tiny"
    sim.close()
    message = load_error_of_gl()
    assert "camera.renderer" in message and "libEGL.so.1" in message


def load_error_of_gl() -> str:
    """The one-line error of making the centering simulation with renderer = "gl"."""
    from surgisim.errors import ScenarioError

    with pytest.raises(ScenarioError) as info:
        make_simulation(load("laparoscope_centering", ('camera.renderer="gl"',)))
    message = str(info.value)
    assert "\n" not in message and "laparoscope_centering.toml" in message
    return message
