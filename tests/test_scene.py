"""The PyBullet world's posing and reading (world/scene.py): joints set in one call pose the
links as one reset per joint does and leave the joints at rest; a closed scene raises rather
than reach the world that took its id."""
import numpy as np
import pytest

from surgisim import ROOT
from surgisim.world.scene import Lighting, Scene, pb

URDF = ROOT / "robots" / "flexible_endoscope.urdf"


def test_set_joints_poses_as_one_reset_per_joint_and_leaves_the_joints_at_rest():
    """The 16-joint endoscope chain, its joints moving before each pose."""
    one_call, per_joint = Scene(), Scene()
    body, _ = one_call.load_robot(URDF, np.eye(4))
    other, _ = per_joint.load_robot(URDF, np.eye(4))
    n = one_call.client.getNumJoints(body)
    movable = [j for j in range(n) if one_call.client.getJointInfo(body, j)[2] != pb.JOINT_FIXED]
    rng = np.random.default_rng(2)
    worst_rate, same = 0.0, True
    for _ in range(20):
        q = rng.uniform(-0.3, 0.3, len(movable))
        for j in movable:
            one_call.client.resetJointState(body, j, 0.1, targetVelocity=2.0)
        one_call.set_joints(body, q)
        for j, qj in enumerate(q):
            per_joint.client.resetJointState(other, j, float(qj))
        states = one_call.client.getLinkStates(body, list(range(n)), computeForwardKinematics=True)
        expected = per_joint.client.getLinkStates(other, list(range(n)), computeForwardKinematics=True)
        same &= states == expected
        worst_rate = max(worst_rate, max(abs(s[1]) for s in one_call.client.getJointStates(body, movable)))
    one_call.close()
    per_joint.close()
    assert same and worst_rate == 0.0, worst_rate


def test_a_closed_scene_raises_and_leaves_the_next_scenes_world_alone():
    closed = Scene()
    closed.load_robot(URDF, np.eye(4))
    closed.close()
    other = Scene()                     # PyBullet gives it the closed scene's id
    body, _ = other.load_robot(URDF, np.eye(4))
    for call in (lambda: closed.set_joints(body, [0.3]), lambda: closed.link_frames(body, [0]),
                 lambda: closed.ray_cast(np.zeros(3), np.ones(3)),
                 lambda: closed.render([1.0] * 16, [1.0] * 16, 8, 8, np.ones(3), Lighting())):
        with pytest.raises(pb.error):
            call()
    q0 = other.client.getJointState(body, 0)[0]
    other.close()
    assert q0 == 0.0
