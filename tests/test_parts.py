"""A user's parts named from a scenario: a perception of one's own is the one the loop uses."""
import numpy as np

import surgisim
from surgisim.scenario import load

BIASED = '''
from surgisim.vision.spots import SpotPerception
from surgisim.parts import Measurement


class Biased(SpotPerception):
    """The spot detector, its pixel reported OFFSET_PX to the right (a miscalibrated detector)."""
    OFFSET_PX = 3.0

    def perceive(self, frame):
        m = super().perceive(frame)
        spot = m.get("spot")
        return Measurement(m.t, m.encoders, {"spot": None if spot is None else spot + [self.OFFSET_PX, 0.0]}, m.detail)
'''


def test_a_perception_named_in_the_scenario_drives_the_loop(tmp_path, monkeypatch):
    (tmp_path / "my_vision.py").write_text(BIASED)
    monkeypatch.chdir(tmp_path)
    sc = load("laparoscope_centering", ("vision.perception=my_vision:Biased", "vision.threshold=180",
                                        "run.duration_s=3"))
    sim = surgisim.simulation(sc)
    try:
        metrics = sim.run()
        true_px = np.array(sim.true_px[-1])
    finally:
        sim.close()
    # the law centres what it is told: the true spot ends OFFSET_PX to the left of the goal
    np.testing.assert_allclose(true_px - sim.desired_px, [-3.0, 0.0], atol=0.3)
    assert abs(metrics["final_error_px"] - 3.0) < 0.3 and metrics["final_measured_error_px"] < 0.3
