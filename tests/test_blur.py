"""Motion blur (camera.exposure_s, camera.blur_samples; runner.Loop): a frame integrates the scene
over its exposure, so a moving spot is detected at the mean of its positions over the exposure,
not where it was when the exposure began (issue 16, item 4)."""
import numpy as np
import pytest

EXPOSURE = ("camera.exposure_s=0.015", "camera.noise_std=0", "robot.encoder_noise_counts=0", "run.duration_s=0.3")


class ConstantRates:
    """A controller: the same joint rates at every control step (rad/s)."""

    def __init__(self, rates: np.ndarray):
        self.rates = rates

    def command(self, t, measurement, encoders):
        return self.rates


class Spots:
    """An observer keeping each delivered frame's encoders and detected spot."""

    def __init__(self):
        self.rows = []

    def frame(self, sim, frame, measurement):
        self.rows.append((frame.encoders.copy(), measurement.get("spot")))


@pytest.mark.parametrize("rates", [[0.8, 0.0, 0.0, 0.0], [0.0, 0.8, 0.0, 0.0]])
def test_a_blurred_spot_is_found_at_its_mean_position_over_the_exposure(make_sim, rates):
    """The centering camera swept at 0.8 rad/s (ideal drives, the spot crossing the image at about
    560 px/s) with a 15 ms exposure: the true spot's projection from the true holder's camera at
    each of the 16 renders' times (the joints latched at the exposure plus the rates times the
    offset, the encoders exact here), averaged, is the exposure's mean position, 4.0-4.7 px from
    where the exposure began. Blurred, the spot is detected within 0.25 px of that mean (0.19 at
    worst, measured; the detector finds a still spot within 0.24 px of its projection), and the
    median within 0.1 px; one render at the exposure's start is detected beside the start, 3.5 px
    and more from the mean."""
    rates = np.array(rates)
    found = {}
    for samples in (16, 1):
        sim = make_sim("laparoscope_centering", *EXPOSURE, f"camera.blur_samples={samples}")
        sim.controller = ConstantRates(rates)
        spots = Spots()
        sim.attach(spots)
        sim.run()
        found[samples] = spots.rows[1:]               # the first frame was exposed before the first command
    offsets = (np.arange(16) + 0.5) / 16 * 0.015       # the middles of 16 equal parts of the exposure
    to_mean, instant = [], []
    for (q, blurred), (q1, still) in zip(found[16], found[1]):
        np.testing.assert_array_equal(q, q1)           # the same path: the law does not look at the images
        if blurred is None or still is None:
            continue
        poses = [sim.plant.holder.tool_pose(q + rates * s) for s in offsets]
        mean = np.mean([sim.project_truth(M, sim.laser.spot.point) for M in poses], axis=0)
        start = sim.project_truth(sim.plant.holder.tool_pose(q), sim.laser.spot.point)
        assert np.linalg.norm(mean - start) > 3.2
        to_mean.append(np.linalg.norm(blurred - mean))
        instant.append(np.linalg.norm(still - mean))
    assert len(to_mean) >= 8
    assert max(to_mean) < 0.25 and np.median(to_mean) < 0.11, to_mean
    assert min(instant) > 3.2, instant


def test_a_rolling_shutter_finds_the_spot_where_its_row_was_read(make_sim):
    """The camera swept at 0.8 rad/s in yaw, an instant exposure, the rows read out over 10 ms
    top to bottom (48 bands of 5 rows): the spot is detected within 0.25 px of its projection at
    the time its row was read (the row from the projection itself, once refined; 0.17 at worst,
    measured), 3.3-4.2 px from where a global shutter saw it at the frame's start (rows 143-181,
    6-7.5 ms after the top row)."""
    rates = np.array([0.0, 0.8, 0.0, 0.0])
    sim = make_sim("laparoscope_centering", "camera.noise_std=0", "robot.encoder_noise_counts=0", "run.duration_s=0.3",
                   "camera.readout_s=0.01", "camera.readout_bands=48")
    sim.controller = ConstantRates(rates)
    spots = Spots()
    sim.attach(spots)
    sim.run()
    height = sim.scenario.camera.height

    def seen(q, delay):
        return sim.project_truth(sim.plant.holder.tool_pose(q + rates * delay), sim.laser.spot.point)

    to_row, to_start = [], []
    for q, spot in spots.rows[1:]:
        if spot is None:
            continue
        start = seen(q, 0.0)
        at_row = seen(q, 0.01 * start[1] / height)
        at_row = seen(q, 0.01 * at_row[1] / height)
        to_row.append(np.linalg.norm(spot - at_row))
        to_start.append(np.linalg.norm(spot - start))
    assert len(to_row) >= 8
    assert max(to_row) < 0.25, to_row
    assert min(to_start) > 2.5, to_start
