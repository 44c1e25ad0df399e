"""Krupa's laser-pointing instrument: blink-synchronised detection, cross-ratio depth, J_w
identification, retrieval and positioning; physical results against ground truth."""
import numpy as np
import pytest

from surgisim.scenario import load
from surgisim.tasks import make_simulation
from surgisim.vision.blink import BlinkDetector, BlinkParams
from surgisim.world.lights import on_fraction
from conftest import entity_rows

PARAMS = BlinkParams(diff_threshold=50, min_area_px=4, max_area_px=400, max_elongation=3.0, max_motion_px=6,
                     collinear_tol_px=1.0)


@pytest.fixture(scope="module")
def krupa_run():
    sim = make_simulation(load("krupa_retrieval"))
    metrics = sim.run()
    yield sim, metrics
    sim.close()


def test_scenario_meets_its_criteria(krupa_run):
    sim, m = krupa_run
    failed = [str(c) for c in sim.scenario.expect if not c.holds(m)]
    assert not failed, (failed, m)
    assert m["jw_stable"] and m["detection_precision"] >= 0.99 and m["detection_recall"] >= 0.98
    assert sim.stages.stage == "position" and m["retrieval_time_s"] > 0
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0


def test_open_loop_jw_is_within_10_percent_of_the_true_jacobian(krupa_run):
    _, m = krupa_run
    assert m["jw_relative_error"] < 0.10


def test_the_instrument_starts_out_of_view_and_ends_in_view(krupa_run):
    sim, _ = krupa_run
    first_led_frame, last_led_frame = sim.true_leds_px([sim.frames[1], [f for f in sim.frames if f["group"] == "led"][-1]])
    assert np.isnan(first_led_frame).all()
    assert not np.isnan(last_led_frame).any()


def test_distractors_are_never_reported(krupa_run):
    """The static streak, the bright patch and the 7 Hz flasher are all in view and bright, and
    every reported feature near one of them is a true spot or marker passing by."""
    sim, m = krupa_run
    distractors = [sim.project_truth(sim.wMc, p) for p in sim.distractor_points]
    assert len(distractors) == 3 and not np.isnan(distractors).any()
    reported = 0
    for f, leds_px in zip(sim.frames, sim.true_leds_px(sim.frames)):
        if f["detection"].features is None:
            continue
        truth = np.vstack([f["truth"]["spots_px"], leds_px])
        for p in f["detection"].features:
            reported += 1
            if min(np.linalg.norm(p - d) for d in distractors) < 4.0:
                assert np.nanmin(np.linalg.norm(truth - p, axis=1)) < 2.0
    assert reported > 1000 and m["detection_precision"] == 1.0


def test_blink_filter_rejects_static_and_off_frequency_lights():
    """Synthetic 50 fps sequence: spots on even frames, LEDs on odd frames, a static bright blob
    and a light flashing at 7 Hz, all the same size and brightness."""
    import cv2

    detector = BlinkDetector(PARAMS)
    spots = [(100, 100), (130, 90), (150, 120), (115, 135)]
    leds = [(200, 60), (220, 70), (240, 80)]
    static, flasher = (60, 200), (250, 200)
    rng = np.random.default_rng(0)
    found = {"laser": 0, "led": 0}
    for k in range(60):
        img = np.clip(rng.normal(90, 3, (240, 320, 3)), 0, 255).astype(np.uint8)
        lit = spots if k % 2 == 0 else leds
        on = [static] + ([flasher] if on_fraction(k / 50, k / 50 + 0.004, 1 / 7) > 0.5 else []) + lit
        for u, v in on:
            cv2.circle(img, (u, v), 3, (230, 230, 230), -1)
        det = detector.detect(img, "laser" if k % 2 == 0 else "led")
        if k >= 2:
            assert det.status == "found", (k, det.status)
            expected = np.array(spots if k % 2 == 0 else leds, float)
            assert np.abs(np.sort(det.features, axis=0) - np.sort(expected, axis=0)).max() < 0.5
            found[det.group] += 1
    assert found == {"laser": 29, "led": 29}


def held_still(done, depth_mm: float):
    """The finished run's instrument held still (gains 0, J_w given) at depth_mm from the tissue,
    with the LEDs' offsets as built (calibration.scale = 0): the geometry's own accuracy."""
    q = done.plant.q.copy()
    q[2] += done.true_depth() - depth_mm / 1e3
    jw = done.stages.jw_hat.reshape(-1).tolist()
    return make_simulation(load("krupa_retrieval", (f"instrument.q0={q.tolist()}", f"controller.jw_px_per_rad={jw}",
                                                    "controller.gain=0", "controller.depth_gain=0",
                                                    "calibration.scale=0")))


@pytest.mark.parametrize("depth_mm", [8.0, 10.0, 20.0, 30.0, 40.0])
def test_cross_ratio_depth_matches_truth(krupa_run, depth_mm):
    """At depths from 8 to 40 mm (at 5 mm the shaft's end hides a spot from this camera, so the
    spot centre is lost, reported as lost). The LEDs are balls on the shaft, and the shaft hides
    part of each: their image centroids lie off their centres' projections (next test), so the
    cross-ratio depth is 0.6-1.4 mm off here (it was 0.08 mm when the LEDs were drawn where
    their centres project)."""
    done, _ = krupa_run
    sim = held_still(done, depth_mm)
    sim.run(0.3)
    truth = sim.true_depth()
    assert truth == pytest.approx(depth_mm / 1e3, abs=2e-3)
    assert sim.depth is not None
    assert abs(sim.depth.value - truth) < 2e-3, (sim.depth.value, truth)
    sim.close()


def test_the_leds_are_found_off_their_centres_projections_along_the_shaft(krupa_run):
    """The LEDs are rendered as balls, the shaft running through them: where vision finds each
    (its blob's centroid) is not where its centre projects, so the cross-ratio's collinear image
    points are measured, not given. At 20 mm the found centroids lie 0.8-1.7 px from the centres'
    projections, along the markers' line (the shaft's image), and 0.2-0.4 px from the centroid of
    the balls' visible surface (krupa.seen_centroid: the detection's truth)."""
    done, _ = krupa_run
    sim = held_still(done, 20.0)
    sim.run(0.3)
    off_centre, off_seen = [], []
    for f, leds_px in zip(sim.frames[2:], sim.true_leds_px(sim.frames[2:])):
        if f["group"] == "led" and f["detection"].features is not None:
            found = np.array(f["detection"].features)
            centres = sim.project_truth(f["truth"]["wMc"], f["truth"]["led_centres_m"])
            for truth, offsets in ((centres, off_centre), (leds_px, off_seen)):
                offsets.append(found[np.linalg.norm(found[:, None] - truth[None], axis=2).argmin(axis=0)] - truth)
    sim.close()
    off_centre, off_seen = np.mean(off_centre, axis=0), np.mean(off_seen, axis=0)  # per LED, the noise averaged
    line = (centres[-1] - centres[0]) / np.linalg.norm(centres[-1] - centres[0])
    along, across = off_centre @ line, off_centre @ np.array([-line[1], line[0]])
    assert len(off_centre) == 3 and np.abs(along).max() > 0.5          # not where the centres project ...
    assert np.abs(across).max() < 0.3 * np.abs(along).max()             # ... but along the shaft's image
    assert np.linalg.norm(off_seen, axis=1).max() < 0.7                  # where the visible surface is


def test_at_5_mm_the_occluded_pattern_is_reported_lost_not_guessed(krupa_run):
    done, _ = krupa_run
    q = done.plant.q.copy()
    q[2] += done.true_depth() - 0.005
    sim = make_simulation(load("krupa_retrieval", (f"instrument.q0={q.tolist()}",
                                                   f"controller.jw_px_per_rad={done.stages.jw_hat.reshape(-1).tolist()}",
                                                   "controller.gain=0", "controller.depth_gain=0",
                                                   "calibration.scale=0")))
    sim.run(0.3)
    laser = [f for f in sim.frames[2:] if f["group"] == "laser"]
    assert all(f["detection"].features is None for f in laser) and sim.depth is None
    np.testing.assert_array_equal(sim.plant.q, q)
    sim.close()


def test_a_krupa_recording_holds_both_frame_kinds_and_the_estimates(tmp_path):
    from surgisim.tasks import make_recorder

    sc = load("krupa_retrieval")
    recorder = make_recorder(sc, tmp_path / "k.rrd")
    sim = make_simulation(sc, recorder=recorder)
    sim.run(1.5)
    recorder.close()
    sim.close()
    rows = entity_rows(tmp_path / "k.rrd")
    for entity in ("/world/camera/laser", "/world/camera/led", "/world/camera/laser/detected",
                   "/world/camera/laser/rejected", "/plots/stage", "/plots/jw/estimate", "/plots/jw/true",
                   "/plots/depth/true", "/plots/centre_error/measured", "/world/laser/beams", "/events"):
        assert rows[entity] > 0, entity


@pytest.mark.parametrize("overrides", [("lights.phase_s=0.02",), ("lights.period_scale=1.1",)])
def test_desynchronised_blinking_is_reported_lost_and_the_robot_holds_still(overrides):
    """phase 20 ms: lasers light the odd frames and LEDs the even ones, the opposite of what
    vision expects; a blink clock 10% slow: the pulses drift off the exposures."""
    sim = make_simulation(load("krupa_retrieval", overrides))
    q0 = sim.plant.q.copy()
    m = sim.run(2.0)
    np.testing.assert_array_equal(sim.plant.q, q0)
    assert all(f["detection"].features is None for f in sim.frames)
    assert m["features_lost_frames"] >= 5  # frames with a group lit and in view, yet none reported
    sim.close()


def test_a_slightly_slow_blink_clock_gives_lost_features_not_wrong_ones_and_holds_when_lost(krupa_run):
    """A blink clock 2% slow: in some frames the pulses miss the exposures, in others they light
    them partly. J_w given, so every move is closed-loop."""
    done, _ = krupa_run
    jw = done.stages.jw_hat.reshape(-1).tolist()
    sim = make_simulation(load("krupa_retrieval", ("lights.period_scale=1.02", f"controller.jw_px_per_rad={jw}")))
    held = moved = 0
    for _ in range(int(3.0 / sim.dt)):
        sim.step()
        if (sim.n - 1) % sim.control_every == 0:
            if sim.centre is None:
                np.testing.assert_array_equal(sim.last_command[:2], 0.0)
                held += 1
            else:
                moved += 1
    m = sim.metrics(1.0)
    assert held > 10 and moved > 10
    assert m["features_lost_frames"] > 3
    assert m["detection_precision"] >= 0.99
    sim.close()


@pytest.mark.parametrize("override, key", [
    ("controller.jw_px_per_rad=[1, 2, 2, 4]", "controller.jw_px_per_rad"),
    ("phantom.flashers=[[0, 0, 0]]", "phantom.flashers"),
    ("instrument.led_offsets_m=[0.05, 0.03, 0.01]", "instrument.led_offsets_m"),
    ("camera.target_m=[-0.04, -0.06, 0.18]", "camera.target_m"),
    ("controller.identify_time_s=0.01", "controller.identify_time_s"),
])
def test_bad_krupa_values_give_one_line(override, key):
    from surgisim.errors import ScenarioError

    with pytest.raises(ScenarioError) as info:
        load("krupa_retrieval", (override,))
    assert key in str(info.value) and "\n" not in str(info.value)


def test_an_instrument_urdf_without_fibres_is_refused():
    from surgisim.errors import ScenarioError

    with pytest.raises(ScenarioError, match=r"instrument.urdf: expected links fibre_0.*missing"):
        make_simulation(load("krupa_retrieval", ("instrument.urdf='robots/laparoscope_holder.urdf'",)))


def test_the_true_jw_leaves_the_simulated_robot_where_it_is(krupa_run, monkeypatch):
    """Truth finite differences use the holder's model, not the PyBullet robot: no joint is set
    while J_w is measured, and the beams from the model's fibre frames are PyBullet's."""
    sim, _ = krupa_run
    moved = []
    monkeypatch.setattr(sim.scene, "set_joints", lambda *args: moved.append(args))
    J = sim.true_jw()
    assert not moved and np.all(np.isfinite(J)) and np.abs(np.linalg.det(J)) > 0
    for (o_model, d_model), (o_bullet, d_bullet) in zip(sim._fibre_rays(sim.plant.q), sim._fibre_rays()):
        assert np.linalg.norm(o_model - o_bullet) < 1e-9 and np.linalg.norm(d_model - d_bullet) < 1e-9


def test_a_hidden_spot_is_carried_from_the_last_group_for_carry_frames_only():
    """Four spots turning and drifting (0.6 px and 0.4 degrees a frame); one stops showing
    (hidden) from frame 10. With carry_frames 3 its place is completed for three laser frames,
    within 0.3 px of where it is drawn meanwhile, then the group is lost, until the spot has shown in two
    laser frames again (the blink filter's test) and the group is found whole."""
    import cv2

    detector = BlinkDetector(BlinkParams(**{**PARAMS.__dict__, "carry_frames": 3}))
    spots = np.array([(100.0, 100.0), (130.0, 92.0), (148.0, 121.0), (114.0, 133.0)])
    centre = spots.mean(axis=0)
    rng = np.random.default_rng(1)
    statuses, errors = [], []
    for k in range(30):
        a = np.radians(0.4 * k)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        now = (spots - centre) @ rot.T + centre + 0.6 * k
        img = np.clip(rng.normal(90, 3, (240, 320, 3)), 0, 255).astype(np.uint8)
        if k % 2 == 0:
            for i, (u, v) in enumerate(now):
                if not (i == 2 and 10 <= k < 20):
                    cv2.circle(img, (round(u * 16), round(v * 16)), 48, (230, 230, 230), -1, cv2.LINE_AA, shift=4)
        det = detector.detect(img, "laser" if k % 2 == 0 else "led")
        if k % 2 == 0 and k >= 4:
            statuses.append(det.status.split(":")[0])
            if det.status.startswith("carried"):
                errors.append(np.linalg.norm(det.features - now[2], axis=1).min())
    assert statuses == ["found"] * 3 + ["carried"] * 3 + ["lost"] * 3 + ["found"] * 4, statuses
    assert max(errors) < 0.3, errors


def test_the_leds_truth_is_the_same_frame_by_frame_and_all_frames_at_once():
    """seen_centroid over a stack of frames (how true_leds_px scores a run) gives each frame's own
    pixels: camera, balls on the shaft and tip moved from frame to frame, some balls out of view."""
    from surgisim.camera.model import Intrinsics
    from surgisim.tasks.krupa import look_at, seen_centroid

    rng = np.random.default_rng(5)
    intrinsics = Intrinsics(400.0, 400.0, 159.5, 119.5, 320, 240)
    wMc = np.array([look_at(rng.normal(0, 0.01, 3) + [0, 0, 0.2], rng.normal(0, 0.02, 3)) for _ in range(12)])
    tips = rng.normal(0, 0.02, (12, 3)) + [0.0, 0.0, 0.06]     # the shaft coming in from the side
    wMtip = np.array([look_at(tip, tip + [1.0, rng.normal(0, 0.3), -0.3]) for tip in tips])
    centres = wMtip[:, None, :3, 3] - np.array([0.01, 0.02, 0.03])[None, :, None] * wMtip[:, None, :3, 2]
    stacked = seen_centroid(intrinsics, wMc, centres, 0.005, wMtip)    # balls larger than the shaft
    single = np.array([seen_centroid(intrinsics, *frame, 0.005, tip) for *frame, tip in zip(wMc, centres, wMtip)])
    assert np.isfinite(stacked).any() and np.isnan(stacked).any()
    np.testing.assert_allclose(stacked, single, rtol=0, atol=1e-9)


def test_the_truth_hides_what_the_drawn_shaft_hides(krupa_run):
    """Krupa.visible (the spots' truth) tests the shaft as the camera sees it drawn (radius
    DRAWN_SHAFT_RADIUS, 3 mm, not the URDF's 2 mm): a point just past the shaft, seen along a
    ray 2.5 mm from its axis, is hidden; along one 3.5 mm away, it is visible."""
    from surgisim.tasks.krupa import DRAWN_SHAFT_RADIUS, segment_distances

    sim, _ = krupa_run
    eye, wMtip = sim.wMc[:3, 3], sim.plant.link_pose("tip")
    axis = wMtip[:3, 2]
    on_shaft = wMtip[:3, 3] - 0.05 * axis
    across = np.cross(on_shaft - eye, axis)
    across /= np.linalg.norm(across)
    points = np.array([eye + 1.01 * (on_shaft + r * across - eye) for r in (0.0025, 0.0035)])
    distances = segment_distances(eye, points, wMtip[:3, 3], wMtip[:3, 3] - 0.3 * axis)
    assert distances[0] < DRAWN_SHAFT_RADIUS < distances[1]
    np.testing.assert_array_equal(sim.visible(points, wMtip), [False, True])
