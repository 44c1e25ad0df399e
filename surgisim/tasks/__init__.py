"""Tasks: what a scenario's world holds, what its camera sees, and how it is controlled; one
module each, registering a sections.Task as TASK (or several as TASKS): its tables, metrics,
cross-key rules, simulation and recorder. A new module here with a TASK is a new task.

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
import pkgutil

from surgisim.sections import Task


def _registered() -> dict[str, Task]:
    tasks = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        for task in getattr(module, "TASKS", ()) + ((module.TASK,) if hasattr(module, "TASK") else ()):
            if task.name in tasks:
                raise ValueError(f"task {task.name!r} registered twice ({module.__name__})")
            tasks[task.name] = task
    return tasks


#: Every task by name.
TASKS = _registered()


def make_simulation(scenario, recorder=None):
    """The simulation of the scenario's task (a runner.Loop, or a closed-form task)."""
    return TASKS[scenario.task].simulation(scenario, recorder=recorder)


def make_recorder(scenario, path):
    """The task's Rerun recorder (viz/), writing to path; Rerun is imported only here."""
    module, _, name = TASKS[scenario.task].recorder.partition(":")
    run = scenario.sections.get("run")
    return getattr(importlib.import_module(module), name)(path, run.record_image_hz if run else 25.0)
