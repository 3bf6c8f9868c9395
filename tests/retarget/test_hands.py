"""Hands that meet: how far a hand reaches from its wrist frame, the separation a clap's targets
keep, the way each hand is turned, and a G1 clap whose hands meet palm to palm."""

import mujoco
import numpy as np
import pytest
from rt_helpers import J, shared_robot

from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion
from humotion.motion.poses import pose
from humotion.retarget.hands import (
    HandShape,
    hand_shapes,
    hands_apart,
    keep_hand_contact,
)
from humotion.retarget.ik import IkOptions
from humotion.retarget.keyposes import key_frames_of
from humotion.retarget.retarget import Retargeter
from humotion.retarget.robots import load_robot
from humotion.retarget.targets import build_targets, frame_pose

# A hand 0.2 m long past its wrist frame (points along the frame's x), 0.03 m thick; the forearm
# runs along x too, the frame at rest as the world's.
LONG = HandShape(points=np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]]), radius=np.array([0.03, 0.03]),
                 forearm=np.array([0.25, 0.0, 0.0]), rest=np.eye(3))
# A wrist frame that ends its forearm: the forearm capsule behind it, 0.02 thick.
STUB = HandShape(points=np.array([[-0.02, 0.0, 0.0], [-0.2, 0.0, 0.0]]), radius=np.array([0.02, 0.02]),
                 forearm=np.array([0.25, 0.0, 0.0]), rest=np.eye(3))


def test_a_hand_reaches_its_farthest_point_plus_its_radius():
    rot = np.stack([np.eye(3), np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])])  # 0, then 90 deg about z
    u = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(LONG.reach(rot, u), [0.23, 0.23])  # along the hand, as turned
    np.testing.assert_allclose(LONG.reach(rot, -u), [0.03, 0.03])  # back from the wrist frame
    np.testing.assert_allclose(LONG.reach(rot, np.array([[0.0, 1.0, 0.0]] * 2)), [0.03, 0.23])


def test_a_hand_turns_its_forearm_onto_a_direction():
    rot = LONG.rotation(np.array([[0.0, 0.0, -1.0]]))
    np.testing.assert_allclose(rot[0] @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0], atol=1e-12)


def _clap(dist: float, forearm_in: float):
    """Human wrists ``dist`` apart across y, 0.3 m forward, forearms pointing forward and
    ``forearm_in`` towards the other hand; robot targets at the human's."""
    p = np.zeros((1, 21, 3))
    p[0, J["l_wrist"]] = [0.3, dist / 2, 1.2]
    p[0, J["r_wrist"]] = [0.3, -dist / 2, 1.2]
    pos = {"l_wrist": p[:, J["l_wrist"]].copy(), "r_wrist": p[:, J["r_wrist"]].copy()}
    dirs = {"l_wrist": np.array([[1.0, -forearm_in, 0.0]]), "r_wrist": np.array([[1.0, forearm_in, 0.0]])}
    return p, pos, dirs


def test_without_hands_the_targets_keep_the_humans_separation_times_the_scale():
    p, pos, dirs = _clap(0.04, 0.5)
    keep_hand_contact(pos, dirs, p, 0.5)
    np.testing.assert_allclose(pos["l_wrist"][0] - pos["r_wrist"][0], [0.0, 0.02, 0.0], atol=1e-12)
    np.testing.assert_allclose(dirs["l_wrist"], [[1.0, -0.5, 0.0]])  # not turned


def test_far_apart_wrists_are_left_where_they_are():
    p, pos, dirs = _clap(0.30, 0.5)
    before = {k: v.copy() for k, v in pos.items()}
    keep_hand_contact(pos, dirs, p, 0.5, (LONG, LONG), 0.02)
    for k in pos:
        np.testing.assert_array_equal(pos[k], before[k])


def test_long_hands_turn_square_and_keep_their_thickness_apart():
    """Converging forearms would cross 0.2 m hands; square to the line between them, the hands
    are 2 x 0.03 thick, plus the 0.02 margin: the wrist frames 0.08 apart, not the human's 0.02."""
    p, pos, dirs = _clap(0.04, 0.5)
    keep_hand_contact(pos, dirs, p, 0.5, (LONG, LONG), 0.02)
    np.testing.assert_allclose(np.linalg.norm(pos["l_wrist"][0] - pos["r_wrist"][0]), 0.08, atol=1e-9)
    np.testing.assert_allclose(dirs["l_wrist"][0, 1], 0.0, atol=1e-12)  # square to y
    np.testing.assert_allclose(0.5 * (pos["l_wrist"] + pos["r_wrist"]), [[0.3, 0.0, 1.2]])  # about the midpoint


def test_a_wrist_frame_ending_its_forearm_keeps_the_forearms_v():
    """Along the converging forearm the capsule behind the frame recedes from the other hand; square, it
    would not: the V is kept and the frames come closer than the capsules' thickness."""
    p, pos, dirs = _clap(0.04, 1.0)
    keep_hand_contact(pos, dirs, p, 1.0, (STUB, STUB), 0.0)
    np.testing.assert_allclose(dirs["l_wrist"], [[1.0, -1.0, 0.0]])
    along = 0.02 - 0.02 / np.sqrt(2)  # the capsule's end 0.02 behind the frame, 45 deg off, plus its radius
    np.testing.assert_allclose(np.linalg.norm(pos["l_wrist"][0] - pos["r_wrist"][0]), max(0.04, 2 * along), atol=1e-9)


@pytest.mark.parametrize("name", ["humo20", "op3"])
def test_the_bundled_robots_have_hands(name):
    left, right = hand_shapes(load_robot(name))
    for hand in (left, right):
        assert len(hand.geoms) >= 1 and hand.points.shape[1] == 3 and len(hand.points) == len(hand.radius)


def test_a_g1_clap_meets_palm_to_palm():
    """The G1's hands reach 23 cm past its wrist frames. With clap targets at the human's wrist
    gap (2.4 cm after scaling) its key solution crossed the wrists in an X, the hands 85 deg apart;
    at its own contact distance the hands are parallel and their geoms the IK's margin apart."""
    robot = shared_robot("g1")
    stand = pose("stand")
    T, fps = 40, 20.0
    pos = np.repeat(stand[None], T, axis=0).astype(np.float64)
    mask = np.zeros((T, 21), bool)
    mask[0] = mask[-1] = True
    pos[20, J["l_wrist"]] = [0.32, 0.03, 1.28]  # the clap key: wrists 6 cm apart before the chest
    pos[20, J["r_wrist"]] = [0.32, -0.03, 1.28]
    mask[20, [J["l_wrist"], J["r_wrist"]]] = True
    t_ = np.arange(T)
    for j in range(21):  # the frames between keys: linear, as the interpolation fallback
        ok = mask[:, j]
        for k in range(3):
            pos[:, j, k] = np.interp(t_, t_[ok], pos[ok, j, k])
    human = Motion(pos.astype(np.float32), fps, CANONICAL, source="clap")
    frames = key_frames_of(mask)
    rt = Retargeter(robot, IkOptions(playback=True, path_only=True))
    targets = build_targets(human.positions, human.mask, fps, robot, hand_contact=True, key_joints=mask)
    keys = rt.key_solver.solve(targets, frames, human=targets.human, given=mask)
    q = keys.qpos[list(frames).index(20)]
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    axes, errors = [], []
    for fr in targets.frames:
        if fr.joint in ("l_wrist", "r_wrist"):
            xpos, xmat = frame_pose(m, d, fr.name, fr.kind)
            axes.append(xmat[:, 0])  # along the G1's hand
            errors.append(float(np.linalg.norm(xpos - fr.pose[20, 4:])))
    angle = np.degrees(np.arccos(np.clip(axes[0] @ axes[1], -1, 1)))
    apart = hands_apart(robot, q)
    assert angle < 45, f"hands {angle:.0f} deg apart"  # 85 in the X
    assert 0.0 <= apart <= robot.config.collision_margin + 0.015, f"hands {apart * 1000:.0f} mm apart"
    assert max(errors) < 0.03, errors  # the targets are ones the robot reaches
