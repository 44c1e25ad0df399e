"""My own law on the laparoscope_centering scene: the spot's pixel error, proportional, through the
image Jacobian of the two trocar joints (the holder's model, the calibration and a depth guess).

    python examples/my_controller.py                          # in Python, the law swapped in
    surgisim run laparoscope_centering --set controller.law=my_controller:ProportionalLaw   # from examples/
"""
from dataclasses import dataclass

import numpy as np

from surgisim.features.point import interaction_pixel


class ProportionalLaw:
    """q_dot (trocar pitch, yaw) = -gain J^-1 (s - s*), J = L(s, depth_m) J_c[:, :2]; holds when lost."""

    @dataclass(frozen=True)
    class Params:             # its keys join the scenario's [controller] table
        gain: float = 2.0     # 1/s
        depth_m: float = 0.05

    def __init__(self, params, context):
        self.p, self.ctx = params, context

    def command(self, t, measurement, encoders):
        s = measurement.get("spot") if measurement is not None else None
        if s is None:
            return None
        Jc, _ = self.ctx.model.jacobians(encoders)
        J = interaction_pixel(s, self.p.depth_m, self.ctx.calibration) @ Jc[:, :2]
        qdot = np.zeros(4)
        qdot[:2] = -self.p.gain * np.linalg.solve(J, s - self.ctx.desired["spot"])
        return qdot


if __name__ == "__main__":
    import surgisim

    sim = surgisim.simulation("laparoscope_centering")
    sim.controller = ProportionalLaw(ProportionalLaw.Params(), sim.context)
    metrics = sim.run()
    sim.close()
    for criterion in sim.scenario.expect:
        print("ok  " if criterion.holds(metrics) else "FAIL", criterion, metrics[criterion.metric])
