import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS, MIRROR, to_canonical
from humotion.motion.motion import Motion
from humotion.motion.skeleton import Skeleton


def test_canonical_has_the_required_joints():
    for j in ["pelvis", "spine", "chest", "neck", "head", "l_shoulder", "r_elbow", "l_wrist", "r_hip", "l_knee", "r_ankle", "l_toe"]:
        assert j in CANONICAL_JOINTS
    assert CANONICAL.parents[0] == -1
    assert CANONICAL_JOINTS[MIRROR[CANONICAL_JOINTS.index("l_wrist")]] == "r_wrist"


def test_missing_joints_are_masked_not_invented():
    names = ("Hips", "Spine", "Spine1", "Neck", "Head", "LeftArm", "LeftForeArm", "LeftHand", "LeftUpLeg", "LeftLeg")
    sk = Skeleton(names, np.array([-1, 0, 1, 2, 3, 2, 5, 6, 0, 8]))
    m = Motion(np.ones((4, len(names), 3)), 30, sk)
    c = to_canonical(m)
    assert c.mask[:, CANONICAL_JOINTS.index("l_wrist")].all()
    assert not c.mask[:, CANONICAL_JOINTS.index("r_wrist")].any()
    assert (c.positions[:, CANONICAL_JOINTS.index("r_wrist")] == 0).all()


def test_unmappable_skeleton_is_a_clear_error():
    sk = Skeleton(("a", "b"), np.array([-1, 0]))
    with pytest.raises(InputError, match="joint map"):
        to_canonical(Motion(np.zeros((2, 2, 3)), 30, sk))


def test_motion_rejects_nan_naming_the_joint():
    pos = np.zeros((3, 21, 3))
    pos[1, 4, 2] = np.nan
    with pytest.raises(InputError, match="head"):
        Motion(pos, 25, CANONICAL)
