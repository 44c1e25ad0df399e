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
import importlib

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

#: Each task's simulation, and its recorder as "module.Class" in surgisim/viz/, imported by make_recorder
#: only (the recorders import Rerun, which takes seconds to import).
TASKS = {"centering": (Centering, "centering.CenteringRecorder"), "krupa": (Krupa, "krupa.KrupaRecorder"),
         "uncalibrated": (UncalibratedReach, "centering.CenteringRecorder"),
         "alignment": (Alignment, "alignment.AlignmentRecorder"),
         "breathing": (Breathing, "breathing.BreathingRecorder"), "heart": (HeartTracking, "heart.HeartRecorder"),
         "visp_four_points": (VispFourPoints, "free_camera.FreeCameraRecorder"),
         "discrete_delay": (DiscreteDelay, "free_camera.FreeCameraRecorder"),
         "berry": (Berry, "berry.BerryRecorder"), "endoscope": (Endoscope, "endoscope.EndoscopeRecorder")}


def make_simulation(scenario: Scenario, recorder=None):
    """The simulation of the scenario's task (a runner.Loop)."""
    return TASKS[scenario.task][0](scenario, recorder=recorder)


def make_recorder(scenario: Scenario, path):
    """The task's Rerun recorder (a viz.recording.Recording), writing to path."""
    module, name = TASKS[scenario.task][1].split(".")
    recorder = getattr(importlib.import_module(f"surgisim.viz.{module}"), name)
    run = scenario.sections.get("run")
    return recorder(path, run.record_image_hz if run else 25.0)
