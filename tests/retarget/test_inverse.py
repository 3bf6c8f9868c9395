"""robot_pose_to_human: a robot pose becomes canonical joint locations that retarget back to it."""

import numpy as np
import pytest

from humotion.errors import InputError
from humotion.retarget.inverse import robot_pose_to_human

from rt_helpers import J, motion_from


def test_stand_keyframe_maps_to_a_standing_human(humo20):
    angles = dict(zip(humo20.joint_names, humo20.posture()[7:]))
    pos, mask = robot_pose_to_human(humo20, angles)
    assert pos.shape == (21, 3) and pos.dtype == np.float32 and mask.shape == (21,)
    assert mask[[J["pelvis"], J["l_wrist"], J["r_knee"], J["l_toe"], J["head"]]].all()
    assert not mask[J["l_hand"]] and (pos[~mask] == 0).all()
    # A human about 1.6-1.8 m: head near 1.6 m, feet on the floor, left on +y.
    assert 1.4 < pos[J["head"], 2] < 1.8
    assert abs(min(pos[J["l_toe"], 2], pos[J["r_toe"], 2])) < 0.12
    assert pos[J["l_wrist"], 1] > 0 > pos[J["r_wrist"], 1]


def test_pose_round_trips_through_the_retargeter(humo20_retargeter):
    robot = humo20_retargeter.robot
    angles = dict(zip(robot.joint_names, robot.posture()[7:]))
    angles.update(l_sho_pitch=-0.8, l_el=-0.9, r_sho_roll=-0.6, head_pan=0.4)
    pos, mask = robot_pose_to_human(robot, angles)
    T = 40
    res = humo20_retargeter(motion_from(np.repeat(pos[None], T, 0), mask=np.repeat(mask[None], T, 0)))
    assert res.metrics.hand_error_mean_mm < 15.0
    for j in ("l_sho_pitch", "l_el", "r_sho_roll"):
        assert res.motion.angle(j)[-1] == pytest.approx(angles[j], abs=0.15), j


def test_bad_angles_are_named(humo20):
    with pytest.raises(InputError) as e:
        robot_pose_to_human(humo20, {"l_kneee": 0.1})
    assert e.value.field == "l_kneee"
    with pytest.raises(InputError) as e:
        robot_pose_to_human(humo20, {"l_knee": 3.0})
    assert e.value.field == "l_knee"
