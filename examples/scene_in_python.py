"""A scene built in Python rather than TOML: the centering task with the laser aimed where a script
puts it, three specular streaks around that point, and the 4-DOF point IBVS.

    python examples/scene_in_python.py
"""
import math

import surgisim
from surgisim.scenario import from_tables

aim = [0.008, -0.006, 0.03]                      # where the laser points (world, m)
streaks = [[aim[0] + 0.012 * math.cos(a), aim[1] + 0.012 * math.sin(a), math.degrees(a) + 90.0]
           for a in (0.3, 2.4, 4.5)]             # [x_m, y_m, heading_deg] each, on a 12 mm circle

scenario = from_tables({
    "description": "The centering task with a scripted laser aim and streaks around it (4-DOF IBVS).",
    "robot": {"q0": [0.08, -0.05, 0.07, 0.2]},
    "laser": {"aim_m": aim},
    "phantom": {"highlights": streaks},
    "controller": {"dof": 4, "gain": 2.5},
    "run": {"duration_s": 4.0},
    "expect": {"final_error_px": "< 0.5", "settling_time_s": "< 3", "features_lost_frames": "== 0"},
}, name="scripted_centering")

if __name__ == "__main__":
    sim = surgisim.simulation(scenario)
    metrics = sim.run()
    sim.close()
    for criterion in scenario.expect:
        print("ok  " if criterion.holds(metrics) else "FAIL", criterion, metrics[criterion.metric])
