"""surgisim: a simulator for visual servoing of surgical scopes.

Frames, units and signs follow the conventions in README.md: SI units, OpenCV camera frames
(z forward, x right, y down), twists [v; w], transforms named like ViSP (``wMc``).
"""
from pathlib import Path

import cv2

# OpenCV in one thread in every surgisim process, set where any surgisim import passes first: a
# sweep's processes are the parallelism, the bits are the same and it is as fast on these small
# images, and its parallel labelling has had memory bugs on them (cf. opencv/opencv#16410, #27568).
cv2.setNumThreads(1)

__version__ = "0.1.0"

#: Repository root in a checkout: holds robots/, phantoms/ and scenarios/ next to the package. An
#: installed wheel ships them inside the package; surgisim.data.root() finds them in either case.
ROOT = Path(__file__).resolve().parent.parent


def simulation(scenario, *overrides: str):
    """The simulation of a scenario (a bundled name, a .toml path, or a scenario.from_tables(...)
    Scenario), with overrides as --set takes them ("controller.gain=3"). Swap its parts before
    running it: sim.controller, sim.perception, sim.attach(observer) (parts.py); sim.run()
    returns the metrics; sim.close() frees PyBullet."""
    from surgisim import scenario as scenario_mod
    from surgisim.tasks import make_simulation

    if not isinstance(scenario, scenario_mod.Scenario):
        scenario = scenario_mod.load(scenario, overrides)
    elif overrides:
        raise ValueError("overrides apply to a scenario loaded by name or path; give them to from_tables")
    return make_simulation(scenario)
