"""The fulcrum holder as a plant: joint-rate commands through the drives to the joints.

A command (joint rates, rad/s and m/s) is clipped to the velocity limits when it reaches the
drives; over each physics step the drives respond (a first-order lag and an acceleration limit,
ideal by default, kinematics/joints.py; or each axis behind computed torque with its velocity
loop, inertia error and friction, kinematics/axes.py), the joints move by the drives' mean rate over the
step (the lag's exact solution: the same motion whatever the physics step) within their position
limits and PyBullet's robot is posed; the fulcrum error is measured on PyBullet's shaft link (truth). The
encoders are read once a physics step: the joints plus a Gaussian reading noise of
encoder_noise_counts counts (its standard deviation), rounded to the encoders' resolution; every
read within a step gives that reading, so that who reads does not change the draws.

The plant counts, from its true state over the physics steps it has advanced, the steps at whose
end a joint lies beyond its position limits (joint_limit_violations) and the steps over which a
joint moved faster than its velocity limit (velocity_limit_violations: the rate it actually moved,
(q_next - q) / dt, against the plant's velocity_limit), each past the rounding tolerances of
kinematics/joints.py. The drives and the clamp keep both at zero; a step that broke a limit counts
once, however many joints broke it.
"""
import contextlib

import numpy as np

from surgisim.fields import resolve
from surgisim.kinematics.axes import AxisModel, VelocityLoop
from surgisim.kinematics.joints import Lag, beyond_position, beyond_rate, integrate, quantised, saturate
from surgisim.kinematics.rcm import SHAFT_LINK, FulcrumHolder, fulcrum_error
from surgisim.linalg import homogeneous, rpy_matrix
from surgisim.errors import ScenarioError, loading


ENCODER_STREAM = 0xE9C0   # the seed's stream for the encoders' reading noise


class FulcrumPlant:
    """The holder of the scenario table `key` ("robot", "instrument"); tool_frame the URDF link
    its kinematics are about (the camera, the instrument tip), chosen by the scenario key
    frame_key; seed the run's (run.seed), for the encoders' noise."""

    inputs = 4      # a command's length: the joint rates (pitch, yaw rad/s, insertion m/s, roll rad/s)

    def __init__(self, scene, source: str, cfg, key: str, tool_frame: str, frame_key: str, seed: int):
        self.scene = scene
        self.wMt = homogeneous(rpy_matrix(np.radians(cfg.trocar_rpy_deg)), cfg.trocar_xyz)
        urdf = resolve(cfg.urdf)
        with loading(source, f"{key}.urdf"):
            self.robot, self.links = scene.load_robot(urdf, self.wMt)
        if tool_frame not in self.links:
            raise ScenarioError(f"{source}: {frame_key}: no link {tool_frame!r} in {urdf.name} "
                                f"(links: {', '.join(self.links)})")
        with loading(source, f"{key}.urdf"):
            self.holder = FulcrumHolder(urdf, tool_frame, self.wMt)
        self.tool_frame = tool_frame
        self.shaft_link = self.links[SHAFT_LINK]
        self.encoder_resolution = np.array(cfg.encoder_resolution)
        self.encoder_noise = cfg.encoder_noise_counts
        self.rng = np.random.default_rng([seed, ENCODER_STREAM])
        accel_limit = np.array(cfg.accel_limit) if cfg.accel_limit else np.full(4, np.inf)
        if cfg.drive == "velocity_loop":     # time_constant_s > 0 (checks.check_loop)
            self.drive = VelocityLoop(AxisModel(1.0 / cfg.time_constant_s, cfg.integral_time_s, cfg.inertia_ratio,
                                                cfg.viscous_friction, cfg.coulomb_friction, accel_limit), 4)
        else:
            self.drive = Lag(cfg.time_constant_s, accel_limit)
        self.velocity_limit = np.array(cfg.velocity_limit) if cfg.velocity_limit else self.holder.velocity_limit
        q0 = np.array(cfg.q0)
        if np.any(q0 < self.holder.lower) or np.any(q0 > self.holder.upper):
            raise ScenarioError(f"{source}: {key}.q0: expected values within the joint limits "
                                f"{np.round(self.holder.lower, 4).tolist()} .. {np.round(self.holder.upper, 4).tolist()}, "
                                f"got {list(cfg.q0)}")
        self.q = q0
        self.qdot_cmd = np.zeros(4)
        self.qdot = np.zeros(4)
        self.drive_speed = 1.0      # the drives' output as a fraction of their response (a stall: faults.py)
        self.scene.set_joints(self.robot, self.q)
        self.fulcrum_now = self.fulcrum_max = self.fulcrum_error()
        self.joint_limit_violations = 0      # physics steps (see the module docstring)
        self.velocity_limit_violations = 0
        self.reading = self._read()

    def _read(self) -> np.ndarray:
        noise = self.encoder_noise * self.rng.standard_normal(4) if self.encoder_noise > 0 else 0.0
        return quantised(self.q + noise * self.encoder_resolution, self.encoder_resolution)

    def encoders(self) -> np.ndarray:
        """The joints as the encoders read them in this physics step (see the module docstring)."""
        return self.reading.copy()

    def camera_pose(self) -> np.ndarray:
        """The tool frame's pose as PyBullet has it (the camera, eye-in-hand)."""
        return self.link_pose(self.tool_frame)

    @contextlib.contextmanager
    def ahead(self, s: float):
        """PyBullet's robot posed as the joints will be s seconds on (s within a physics step or a
        few) under the command the drives have now, within the position limits; posed back after
        (a blurred frame's renders: runner.Loop)."""
        _, mean = self.drive.respond(self.qdot, self.qdot_cmd, s, commit=False)
        self.scene.set_joints(self.robot, integrate(self.q, self.drive_speed * mean, s, self.holder.lower, self.holder.upper)[0])
        try:
            yield
        finally:
            self.scene.set_joints(self.robot, self.q)

    def command(self, qdot: np.ndarray | None) -> None:
        self.qdot_cmd = np.zeros(4) if qdot is None else saturate(qdot, self.velocity_limit)

    def advance(self, dt: float) -> None:
        end, mean = self.drive.respond(self.qdot, self.qdot_cmd, dt)
        lower, upper = self.holder.lower, self.holder.upper
        self.q, moved = integrate(self.q, self.drive_speed * mean, dt, lower, upper)
        # the drives' rates at the step's end; a joint stopped at a limit keeps what it moved
        stopped = ((self.q <= lower) & (mean < 0)) | ((self.q >= upper) & (mean > 0))
        self.qdot = np.where(stopped, moved, self.drive_speed * end)
        self.joint_limit_violations += beyond_position(self.q, lower, upper)
        self.velocity_limit_violations += beyond_rate(moved, self.velocity_limit)
        self.scene.set_joints(self.robot, self.q)
        self.reading = self._read()
        self.fulcrum_now = self.fulcrum_error()
        self.fulcrum_max = max(self.fulcrum_max, self.fulcrum_now)

    def fulcrum_error(self) -> float:
        p, R = self.scene.link_frame(self.robot, self.shaft_link)
        return fulcrum_error(self.wMt[:3, 3], p, R[:, 2])

    def link_pose(self, link: str) -> np.ndarray:
        """World pose of a robot link, as PyBullet has it (truth)."""
        return self.link_poses([link])[0]

    def link_poses(self, links: list[str]) -> list[np.ndarray]:
        """link_pose of several links, in one call."""
        return [homogeneous(R, p) for p, R in self.scene.link_frames(self.robot, [self.links[k] for k in links])]
