"""The plants' contract under random command sequences (hypothesis; plants/): whatever finite
command reaches them, huge, flipping sign or None (hold still), the fulcrum holder's joints stay
within their position limits, move no faster than the drives' velocity limits and keep the shaft
through the trocar, and None decelerates as the drives do; the endoscope's configuration stays
within its URDF's limits (the section's stop) and None holds it; the free camera moves exactly as
commanded and None stops it. The runner rejects non-finite commands before they reach a plant
(rejected_commands), so the plants are driven with finite ones only. The plants' own counts of
steps beyond the limits stay zero here, and count when the limits are bypassed.

One PyBullet scene per module holds every plant; each example starts its plant from a state it
draws (joints, motors), the drives at rest.
"""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surgisim.kinematics.transmission import CableDrive
from surgisim.plants import fulcrum
from surgisim.plants.endoscope import CableEndoscope
from surgisim.plants.free_camera import FreeCamera
from surgisim.scenario import load
from surgisim.world.scene import Scene

DT = 0.002                      # the holder scenarios' physics step, s
CAMERA_DT = 0.04                # a free camera stepped once per 25 Hz frame (berry), s
ENDOSCOPE_DT = 0.02             # endoscope_breathing's physics step, s
#: derandomized: the same examples every run (deadline off: the machine is shared, no timed tests)
PROPERTY = settings(max_examples=100, deadline=None, derandomize=True, database=None)

# the holder's drives: ideal; a lag of 20 ms; slow drives (lag, acceleration and lowered velocity limits);
# axes behind computed torque, a P velocity loop, the inertia 1.5x the model's, viscous and Coulomb friction
# (the encoders' reading noise off: test_holder_encoders_read_to_a_count_with_their_noise has it)
DRIVES = {"ideal": {"encoder_noise_counts": 0.0}, "lagged": {"time_constant_s": 0.02, "encoder_noise_counts": 0.0},
          "slow": {"time_constant_s": 0.005, "accel_limit": (4.0, 4.0, 0.2, 8.0), "velocity_limit": (0.5, 0.5, 0.02, 1.0),
                   "encoder_noise_counts": 0.0},
          "torque": {"drive": "velocity_loop", "time_constant_s": 0.01, "inertia_ratio": 1.5, "viscous_friction": 10.0,
                     "coulomb_friction": 0.5, "accel_limit": (40.0, 40.0, 2.0, 80.0), "encoder_noise_counts": 0.0}}
# the transmission: the scenario's (backlash 0.05 rad), and with a dead zone and compliant cables
TRANSMISSIONS = {"scenario": {}, "dead zone, compliance": {"dead_zone_rad": 0.02, "compliance": 0.3}}


@pytest.fixture(scope="module")
def plants():
    scene = Scene()
    holder = load("laparoscope_centering")
    scope = load("endoscope_breathing")
    out = {"holder": {name: fulcrum.FulcrumPlant(scene, holder.source, dataclasses.replace(holder.robot, **drive), "robot",
                                                 holder.robot.camera_frame, "robot.camera_frame", 0)
                      for name, drive in DRIVES.items()},
           "endoscope": {name: CableEndoscope(scene, scope.source, scope.endoscope,
                                              dataclasses.replace(scope.transmission, **cables))
                         for name, cables in TRANSMISSIONS.items()}}
    yield out
    scene.close()


def finite_vectors(n: int, bound: float):
    return st.lists(st.floats(-bound, bound, allow_nan=False, allow_infinity=False), min_size=n, max_size=n).map(np.array)


@st.composite
def sequences(draw, n: int, ordinary: float, huge: float):
    """[(command or None, physics steps it is held)]: ordinary and huge commands, holds, and runs of
    one command flipping sign."""
    command = st.one_of(st.none(), finite_vectors(n, ordinary), finite_vectors(n, huge))
    out = []
    for _ in range(draw(st.integers(1, 8))):
        u, steps = draw(command), draw(st.integers(1, 20))
        flips = draw(st.integers(0, 3)) if u is not None else 0
        out += [(u, steps)] + [(u * (-1.0) ** k, steps) for k in range(1, flips + 1)]
    return out


@st.composite
def holder_starts(draw):
    """(drive name, start joints within the URDF's limits, edges included)."""
    lower, upper = np.array([-1.0472, -1.0472, 0.02, -3.1416]), np.array([1.0472, 1.0472, 0.25, 3.1416])
    q = [draw(st.one_of(st.sampled_from([lo, hi]), st.floats(lo, hi))) for lo, hi in zip(lower, upper)]
    return draw(st.sampled_from(sorted(DRIVES))), np.array(q)


@PROPERTY
@given(start=holder_starts(), sequence=sequences(4, 3.0, 1e12))
def test_holder_stays_within_its_limits_and_holds_as_its_drives(plants, start, sequence):
    name, q = start
    plant = plants["holder"][name]
    lower, upper, vmax = plant.holder.lower, plant.holder.upper, plant.velocity_limit
    np.testing.assert_array_equal([lower, upper], [[-1.0472, -1.0472, 0.02, -3.1416], [1.0472, 1.0472, 0.25, 3.1416]])
    plant.q, plant.qdot = q.copy(), np.zeros(4)     # the drives at rest
    if isinstance(plant.drive, fulcrum.VelocityLoop):
        plant.drive.integral[:] = 0.0               # (its P loop keeps none; a PI loop overshoots a hold)
    counts = plant.joint_limit_violations, plant.velocity_limit_violations
    rate = np.zeros(4)
    for u, steps in sequence:
        plant.command(u)
        for _ in range(steps):
            plant.advance(DT)
            q_next = plant.q.copy()                 # the joints (truth); the encoders read them to a count
            assert np.all(np.abs(plant.encoders() - q_next) <= plant.encoder_resolution / 2 * (1 + 1e-9) + 1e-15)
            assert np.all(np.isfinite(q_next))
            assert np.all(lower <= q_next) and np.all(q_next <= upper), q_next
            moved = (q_next - q) / DT               # how fast each joint actually moved over the step
            assert np.all(np.abs(moved) <= vmax * (1 + 1e-9)), (moved, vmax)
            assert plant.fulcrum_now < 1e-12        # the shaft through the trocar point (PyBullet's links)
            new_rate = plant.qdot.copy()            # the drives' rates at the step's end
            if u is None:      # hold still: the drives decelerate, never reverse (a joint stop halts at once)
                free = (q_next > lower) & (q_next < upper)
                assert np.all(new_rate * rate >= 0.0) and np.all(np.abs(new_rate) <= np.abs(rate) * (1 + 1e-9) + 1e-12)
                assert np.all(moved * rate >= 0.0)  # nor does the joint move back
                lag = plant.drive
                if isinstance(lag, fulcrum.VelocityLoop):   # the drive's limit, and friction's deceleration
                    m = lag.model
                    bound = (m.accel_limit / m.inertia_ratio + m.viscous * np.abs(rate) + m.coulomb) * DT
                    assert np.all(np.abs(new_rate - rate)[free] <= (bound * (1 + 1e-9) + 1e-12)[free])
                elif isinstance(lag, fulcrum.Lag) and lag.time_constant == 0 and np.all(np.isinf(lag.accel_limit)):
                    np.testing.assert_array_equal(moved, 0.0)      # an ideal drive stops within the step
                elif isinstance(lag, fulcrum.Lag) and np.all(np.isinf(lag.accel_limit)):   # no faster than exp(-dt / tau)
                    decay = np.exp(-DT / lag.time_constant)
                    assert np.all(np.abs(new_rate[free]) >= np.abs(rate[free]) * decay * (1 - 1e-9) - 1e-12)
                elif isinstance(lag, fulcrum.Lag):
                    assert np.all(np.abs(new_rate - rate)[free] <= (lag.accel_limit * DT * (1 + 1e-9) + 1e-12)[free])
            q, rate = q_next, new_rate
    assert (plant.joint_limit_violations, plant.velocity_limit_violations) == counts


def test_holder_encoders_read_to_a_count_with_their_noise():
    """The scenario's encoders (noise 0.25 counts, standard deviation, then rounded to a count),
    16,000 readings each: joints held still mid-count read one count off with probability
    2 (1 - Phi(2)) = 4.55%, never two (6 standard deviations); joints at a count's edge read the
    count above half the time; every read within a physics step gives the same reading."""
    scene = Scene()
    holder = load("laparoscope_centering")
    try:
        plant = fulcrum.FulcrumPlant(scene, holder.source, holder.robot, "robot", holder.robot.camera_frame,
                                     "robot.camera_frame", 0)
        r = plant.encoder_resolution
        count = np.array([0.1, -0.2, 0.07, 0.3]) // r

        def readings(offset: float) -> np.ndarray:
            """Counts read, less the count the joints lie in, with the joints at count + offset."""
            plant.q = (count + offset) * r
            out = []
            for _ in range(4000):
                plant.advance(DT)                     # no command: the joints stay where they are
                np.testing.assert_array_equal(plant.encoders(), plant.encoders())
                out.append(np.round(plant.encoders() / r - count, 6))
            np.testing.assert_array_equal(plant.q, (count + offset) * r)
            return np.array(out)

        middle = readings(0.0)
        assert set(np.unique(middle)) <= {-1.0, 0.0, 1.0}
        assert 0.038 < np.mean(middle != 0.0) < 0.054, np.mean(middle != 0.0)
        edge = readings(0.5)
        assert 0.47 < np.mean(edge >= 1.0) < 0.53, np.mean(edge >= 1.0)
    finally:
        scene.close()


def test_holder_counts_the_steps_beyond_its_limits_once_they_are_bypassed(plants):
    """Saturation and clamp replaced by plain Euler steps: 10 rad/s on the trocar pitch from 0.1 rad
    exceeds its 1 rad/s every step and passes its 1.0472 rad limit at step 48 (0.1 + 0.02 x 48 =
    1.06 rad). With the limits in place the same command counts nothing."""
    plant = plants["holder"]["ideal"]
    u = np.array([10.0, 0.0, 0.0, 0.0])
    for bypassed in (True, False):
        with pytest.MonkeyPatch.context() as patch:
            if bypassed:
                patch.setattr(fulcrum, "saturate", lambda qdot, vmax: qdot)
                patch.setattr(fulcrum, "integrate", lambda q, qdot, dt, lower, upper: (q + qdot * dt, qdot))
            plant.q, plant.qdot = np.array([0.1, -0.1, 0.07, 0.3]), np.zeros(4)
            before = np.array([plant.joint_limit_violations, plant.velocity_limit_violations])
            plant.command(u)
            for _ in range(100):
                plant.advance(DT)
            counted = np.array([plant.joint_limit_violations, plant.velocity_limit_violations]) - before
        np.testing.assert_array_equal(counted, [53, 100] if bypassed else [0, 0])


def pybullet_joints_within_limits(plant) -> bool:
    """Every joint PyBullet's chain holds within the URDF's limits (what the renderer poses)."""
    client = plant.scene.client
    for j in range(len(plant.model.joint_names)):
        value, (lower, upper) = client.getJointState(plant.robot, j)[0], client.getJointInfo(plant.robot, j)[8:10]
        if not lower - 1e-9 <= value <= upper + 1e-9:
            return False
    return True


@PROPERTY
@given(name=st.sampled_from(sorted(TRANSMISSIONS)), start=finite_vectors(2, 3.0),
       sequence=sequences(2, 3.0, 1e6))
def test_endoscope_bending_stays_within_its_stop_and_holds_its_setpoints(plants, name, start, sequence):
    """Motor setpoints up to 1e6 rad (the stop, theta = 180 degrees, is 1.8 motor rad away with
    ideal cables); the insertion and roll are held from the table."""
    plant = plants["endoscope"][name]
    model = plant.model
    assert abs(model.theta_max - np.pi) < 1e-12
    plant.drive = CableDrive(plant.params, start)    # the backlash centred on the start
    plant.command(start)
    counts = plant.joint_limit_violations
    setpoint = start
    for u, steps in sequence:
        before = plant.bend.copy(), plant.camera_pose()
        plant.command(u)
        setpoint = setpoint if u is None else u
        np.testing.assert_array_equal(plant.encoders(), setpoint)
        if u is None:        # hold: the setpoints, so the bending and the camera, unchanged
            np.testing.assert_array_equal(plant.bend, before[0])
            np.testing.assert_array_equal(plant.camera_pose(), before[1])
        for _ in range(steps):
            plant.advance(ENDOSCOPE_DT)
        x = model.configuration(plant.controls())
        assert np.all(model.lower <= x) and np.all(x <= model.upper * (1 + 1e-12)), x
        assert np.hypot(*plant.bend) <= model.theta_max * (1 + 1e-12)
        assert pybullet_joints_within_limits(plant)
        assert np.all(np.isfinite(plant.camera_pose()))
    assert plant.joint_limit_violations == counts


def test_endoscope_counts_the_steps_beyond_its_stop_once_it_is_bypassed(plants):
    """Without the stop, 3 motor rad on motor 1 bend the section 5.1 rad (theta_max = pi): every
    physics step counts; with it none does."""
    from surgisim.plants import endoscope

    plant = plants["endoscope"]["scenario"]
    for bypassed in (True, False):
        with pytest.MonkeyPatch.context() as patch:
            if bypassed:
                patch.setattr(endoscope, "within_stop", lambda bend, theta_max: bend)
            plant.drive = CableDrive(plant.params, np.zeros(2))
            before = plant.joint_limit_violations
            plant.command(np.array([3.0, 0.0]))
            for _ in range(10):
                plant.advance(ENDOSCOPE_DT)
            assert plant.joint_limit_violations - before == (10 if bypassed else 0)
            assert (np.hypot(*plant.bend) > np.pi) == bypassed


@PROPERTY
@given(sequence=sequences(6, 2.0, 1e3))
def test_free_camera_moves_as_commanded_and_stops_on_hold(sequence):
    """Each step moves the camera at most |v| dt and turns it by |w| dt (a screw motion: exp6 of the
    twist); odometry integrates v_x, v_y; None leaves it where it is."""
    camera = FreeCamera(np.eye(4))
    odometry = np.zeros(2)
    for u, steps in sequence:
        camera.command(u)
        v, w = (np.zeros(3), np.zeros(3)) if u is None else (u[:3], u[3:])
        for _ in range(steps):
            before = camera.camera_pose().copy()
            camera.advance(CAMERA_DT)
            after = camera.camera_pose()
            if u is None:
                np.testing.assert_array_equal(after, before)
            moved = np.linalg.norm(after[:3, 3] - before[:3, 3])
            assert moved <= np.linalg.norm(v) * CAMERA_DT * (1 + 1e-9) + 1e-12 * (1 + np.abs(before[:3, 3]).max())
            turn = before[:3, :3].T @ after[:3, :3]
            assert abs((np.trace(turn) - 1) / 2 - np.cos(np.linalg.norm(w) * CAMERA_DT)) < 1e-9
            odometry += v[:2] * CAMERA_DT
    R = camera.camera_pose()[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.all(np.isfinite(camera.encoders()))
    np.testing.assert_allclose(camera.encoders(), odometry, rtol=1e-9, atol=1e-12)


def test_the_loop_keeps_non_finite_commands_from_the_holder(make_sim):
    """A law answering NaN and infinity: the loop rejects each command (counted) and the holder
    holds still; its counts report through the run's metrics."""
    class Broken:
        def command(self, t, measurement, encoders):
            return np.array([np.nan, 0.0, np.inf, 0.0])

    sim = make_sim("laparoscope_centering")
    sim.controller, q0 = Broken(), sim.plant.q.copy()
    metrics = sim.run(0.2)                     # 10 control steps at 50 Hz
    assert metrics["rejected_commands"] == 10
    np.testing.assert_array_equal(sim.plant.q, q0)
    assert metrics["joint_limit_violations"] == 0 and metrics["velocity_limit_violations"] == 0
