"""Tasks: what a scenario's world holds, what its camera sees, and how it is controlled.

centering: the laparoscope centres a fixed laser spot (eye-in-hand).
krupa: Krupa's laser-pointing instrument is retrieved and positioned (eye-to-hand).
uncalibrated: the laparoscope reaches an image goal with Broyden's Jacobian, no model at all.
alignment: a fixed camera; the instrument's marker onto a line through two landmarks, then a point.
breathing: the laparoscope keeps a mark on the breathing liver centred, with predicted disturbance.
heart: Krupa's instrument keeps its place over the beating, breathing heart (500 Hz camera).
visp_four_points, discrete_delay: a free camera servoes on points, in closed form.
berry: a free camera moves around an unknown object, keeping it centred at constant size.
endoscope: a cable-driven flexible endoscope keeps a patch of the breathing liver centred (repetitive control).
"""
from surgisim.scenario import Scenario
from surgisim.tasks.alignment import Alignment
from surgisim.tasks.berry import Berry
from surgisim.tasks.breathing import Breathing
from surgisim.tasks.centering import Centering
from surgisim.tasks.endoscope import Endoscope
from surgisim.tasks.free_points import DiscreteDelay, VispFourPoints
from surgisim.tasks.heart import HeartTracking
from surgisim.tasks.krupa import Krupa
from surgisim.tasks.uncalibrated import UncalibratedReach

from surgisim.viz.alignment import AlignmentRecorder
from surgisim.viz.berry import BerryRecorder
from surgisim.viz.breathing import BreathingRecorder
from surgisim.viz.centering import CenteringRecorder
from surgisim.viz.endoscope import EndoscopeRecorder
from surgisim.viz.free_camera import FreeCameraRecorder
from surgisim.viz.heart import HeartRecorder
from surgisim.viz.krupa import KrupaRecorder
from surgisim.viz.recording import Recording

TASKS = {"centering": (Centering, CenteringRecorder), "krupa": (Krupa, KrupaRecorder),
         "uncalibrated": (UncalibratedReach, CenteringRecorder), "alignment": (Alignment, AlignmentRecorder),
         "breathing": (Breathing, BreathingRecorder), "heart": (HeartTracking, HeartRecorder),
         "visp_four_points": (VispFourPoints, FreeCameraRecorder), "discrete_delay": (DiscreteDelay, FreeCameraRecorder),
         "berry": (Berry, BerryRecorder), "endoscope": (Endoscope, EndoscopeRecorder)}


def make_simulation(scenario: Scenario, recorder=None):
    """The simulation of the scenario's task (a runner.Loop)."""
    return TASKS[scenario.task][0](scenario, recorder=recorder)


def make_recorder(scenario: Scenario, path) -> Recording:
    """The task's Rerun recorder, writing to path."""
    run = scenario.sections.get("run")
    return TASKS[scenario.task][1](path, run.record_image_hz if run else 25.0)
