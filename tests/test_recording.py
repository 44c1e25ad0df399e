"""Rerun recording: written without a viewer, holds the expected entities, stays small, shows
what moves, and does not depend on the machine's speed."""
import collections

import numpy as np
import rerun.chunk as rc

from surgisim.viz.centering import CenteringRecorder
from conftest import entity_rows, record_briefly


def test_a_10_s_recording_has_scene_images_and_plots_and_stays_under_30_mb(tmp_path, make_sim):
    path = tmp_path / "run.rrd"
    recorder = CenteringRecorder(path, image_hz=25.0)
    sim = make_sim("laparoscope_centering", recorder=recorder)
    sim.run(10.0)
    recorder.close()
    rows = entity_rows(path)
    for entity in ("/world/organ", "/world/cavity", "/world/trocar", "/world/shaft", "/world/camera",
                   "/world/camera/image", "/world/camera/image/detected", "/world/camera/image/desired",
                   "/world/laser/ray", "/world/laser/spot", "/plots/feature_error/measured",
                   "/plots/joints/q", "/plots/joints/qdot", "/plots/fulcrum_error"):
        assert rows[entity] > 0, entity
    assert rows["/world/camera/image"] >= 250  # 25 Hz JPEGs over 10 s (+ the static pinhole)
    assert path.stat().st_size < 30e6, path.stat().st_size
    reader = rc.RrdReader(str(path))
    assert len(reader.blueprints()) == 1  # the viewer opens on our layout


def test_free_camera_recording_holds_each_run(tmp_path):
    from surgisim.scenario import load
    from surgisim.tasks import make_recorder, make_simulation

    path = tmp_path / "visp.rrd"
    scenario = load("visp_four_points")
    recorder = make_recorder(scenario, path)
    make_simulation(scenario, recorder=recorder).run()
    recorder.close()
    rows = entity_rows(path)
    for run, iterations in (("constant", 191), ("adaptive", 91), ("best", 69)):
        assert rows[f"/world/{run}/path"] > 0 and rows[f"/image/{run}"] > 0
        assert rows[f"/plots/error/{run}"] >= iterations  # one sample per iteration


# --- reading a recording back ------------------------------------------------------------------

def _chunks(path) -> list:
    return list(rc.RrdReader(str(path)).stream().to_chunks())


def _data_columns(chunk) -> list[str]:
    """The component columns of a chunk ("Archetype:component")."""
    return [f.name for f in chunk.to_record_batch().schema if (f.metadata or {}).get(b"rerun:kind") == b"data"]


def _static(path, entity: str) -> dict:
    """The static components of an entity: name -> the value (one row)."""
    out = {}
    for chunk in _chunks(path):
        if chunk.entity_path == entity and chunk.is_static:
            batch = chunk.to_record_batch()
            out.update({name: batch.column(name).to_pylist()[-1] for name in _data_columns(chunk)})
    return out


def _series(path, entity: str, component: str) -> tuple[np.ndarray, list]:
    """(sim_time s, values) of an entity's component over time, in time order."""
    rows = []
    for chunk in _chunks(path):
        if chunk.entity_path == entity and not chunk.is_static and component in _data_columns(chunk):
            batch = chunk.to_record_batch()
            rows += zip([t.total_seconds() for t in batch.column("sim_time").to_pylist()],
                        batch.column(component).to_pylist())
    rows.sort(key=lambda row: row[0])
    return np.array([t for t, _ in rows]), [v for _, v in rows]


def check_nothing_hidden(path) -> None:
    """No component is both static and over time on an entity (the static value hides the others
    in the viewer), nor static twice (the last hides the first)."""
    static, temporal = collections.Counter(), set()
    for chunk in _chunks(path):
        for name in _data_columns(chunk):
            if chunk.is_static:
                static[chunk.entity_path, name] += chunk.num_rows
            else:
                temporal.add((chunk.entity_path, name))
    assert not set(static) & temporal, sorted(set(static) & temporal)
    assert all(n == 1 for n in static.values()), [key for key, n in static.items() if n > 1]


def check_series_colours(path) -> None:
    """Every plot with several series gives each its own colour."""
    for entity in {chunk.entity_path for chunk in _chunks(path) if chunk.entity_path.startswith("/plots")}:
        style = _static(path, entity)
        for kind in ("SeriesLines", "SeriesPoints"):
            names = style.get(f"{kind}:names") or []
            if len(names) > 1:
                colours = style.get(f"{kind}:colors") or []
                assert len(colours) == len(names) and len(set(colours)) == len(names), (entity, names, colours)


def test_the_centering_recording_hides_nothing_and_colours_each_joint(tmp_path, make_sim):
    path = tmp_path / "run.rrd"
    record_briefly(make_sim, "laparoscope_centering", path, 1.0)
    check_nothing_hidden(path)
    check_series_colours(path)
    for entity in ("/plots/joints/q", "/plots/joints/qdot"):
        assert len(set(_static(path, entity)["SeriesLines:colors"])) == 4, entity
    assert (_static(path, "/plots/joints/q")["SeriesLines:colors"]
            == _static(path, "/plots/joints/qdot")["SeriesLines:colors"])
    # the fulcrum holder's error is rounding (~1e-17 m): a flat 0 in the plot, in micrometres
    t, error = _series(path, "/plots/fulcrum_error", "Scalars:scalars")
    assert len(t) >= 50 and all(v == [0.0] for v in error)
    assert "µm" in _static(path, "/plots/fulcrum_error")["SeriesLines:names"][0]


def test_a_fulcrum_error_above_the_floor_is_plotted_in_micrometres(tmp_path):
    """A holder that does leave the fulcrum: its error shows, in µm; rounding below the floor is 0."""
    from types import SimpleNamespace

    from surgisim.viz.recording import FULCRUM_FLOOR_M, SceneRecording

    path = tmp_path / "fulcrum.rrd"
    recorder = SceneRecording(path, 25.0)
    recorder.rec.save(str(path))
    scene = SimpleNamespace(link_frame=lambda robot, link: (np.zeros(3), np.eye(3)))
    for t, error in ((0.0, 3e-17), (0.02, 2.5e-6), (0.04, 0.5 * FULCRUM_FLOOR_M)):
        recorder.state(SimpleNamespace(t=t, scene=scene, plant=SimpleNamespace(q=np.zeros(4), qdot=np.zeros(4),
                                       fulcrum_now=error, robot=0, shaft_link=0)))
    recorder.close()
    _, error = _series(path, "/plots/fulcrum_error", "Scalars:scalars")
    assert error == [[0.0], [2.5], [0.0]]


def test_the_endoscope_recording_shows_the_liver_breathing(tmp_path, make_sim):
    """The organ's pose over time (the motion starts at 3 s, ramped over 1 s), at most 25 Hz of
    simulated time and only when it moves; nothing static hides it."""
    path = tmp_path / "endoscope.rrd"
    sim = record_briefly(make_sim, "endoscope_breathing", path, 5.0)
    check_nothing_hidden(path)
    check_series_colours(path)
    assert "Transform3D:translation" not in _static(path, "/world/organ")
    t, translation = _series(path, "/world/organ", "Transform3D:translation")
    translation = np.array([v[0] for v in translation])
    assert t[0] == 0.0 and np.all(np.diff(t) >= 1 / 25 - 1e-6)
    assert 40 <= len(t) <= 2 + 25 * (5.0 - sim.scenario.motion.start_s)
    assert np.ptp(translation, axis=0).max() > 1e-3  # breathing: 12 mm peak to peak


def test_the_recording_does_not_depend_on_the_machines_speed(tmp_path, make_sim):
    """The same run, once with the recorder held up for 0.25 s every tenth state, as on a loaded
    machine: the same rows of every entity at the same simulated times; the file's size within 15 %
    (the flush every second of wall time cuts chunks where the run's wall time says)."""
    import time

    from surgisim.scenario import load
    from surgisim.tasks import make_recorder

    def record(path, hold_s):
        recorder = make_recorder(load("endoscope_breathing"), path)
        state, calls = recorder.state, [0]

        def slow_state(sim):
            calls[0] += 1
            if calls[0] % 10 == 0:
                time.sleep(hold_s)
            state(sim)

        recorder.state = slow_state
        make_sim("endoscope_breathing", recorder=recorder).run(1.0)
        recorder.close()
        chunks = _chunks(path)
        assert all(set(c.timeline_names) <= {"sim_time"} for c in chunks)   # no wall-clock log_time
        rows = collections.Counter()
        for c in chunks:
            times = c.to_record_batch().column("sim_time").to_pylist() if not c.is_static else [None] * c.num_rows
            rows.update((c.entity_path, c.is_static, t) for t in times)
        return rows, path.stat().st_size, len(chunks)

    fast, fast_bytes, fast_chunks = record(tmp_path / "fast.rrd", 0.0)
    slow, slow_bytes, slow_chunks = record(tmp_path / "slow.rrd", 0.25)   # more flushes: more, smaller chunks
    assert slow == fast
    assert abs(slow_bytes - fast_bytes) <= 0.15 * fast_bytes, (fast_bytes, slow_bytes, fast_chunks, slow_chunks)
