"""A metric of my own, as an observer: how long the true spot stays within 2 px of the goal.

An observer sees every delivered frame with its ground truth (frame.truth) and may report metrics;
truth is for metrics only, never for the controller.

    surgisim run laparoscope_centering --set 'run.observers=["my_metric:TimeNearGoal"]' \
        --set 'expect.time_near_goal_s=">= 2"'          # from examples/
"""
import numpy as np


class TimeNearGoal:
    """Seconds of delivered frames whose true spot lies within RADIUS_PX of the goal pixel."""

    METRICS = ("time_near_goal_s",)   # the names it reports ([expect] may use them)
    RADIUS_PX = 2.0

    def __init__(self):
        self.frames_near = 0

    def frame(self, sim, frame, measurement):
        error = np.linalg.norm(frame.truth["spot_px"] - sim.desired_px)   # nan when out of view: not near
        self.frames_near += bool(error <= self.RADIUS_PX)

    def metrics(self, sim):
        return {"time_near_goal_s": self.frames_near / sim.scenario.camera.rate_hz}
