import numpy as np
import pytest

from humotion.errors import InputError
from humotion.motion.canonical import CANONICAL
from humotion.motion.poses import J, pose, pose_names, rest_pose

REQUIRED = ["stand", "t-pose", "arms-up", "hands-on-hips", "bow", "wave-up", "wave-down", "point-left", "point-right"]


def test_library_has_the_gestures():
    assert set(REQUIRED) <= set(pose_names())


@pytest.mark.parametrize("name", REQUIRED + ["crouch", "raise-left-hand"])
def test_poses_keep_bone_lengths_and_floor(name):
    p = pose(name)
    rest = rest_pose()
    bones = CANONICAL.bone_lengths(p[None])[0]
    np.testing.assert_allclose(bones[1:], CANONICAL.bone_lengths(rest[None])[0][1:], atol=1e-4)
    assert abs(min(p[J["l_toe"], 2], p[J["r_toe"], 2]) - 0.03) < 1e-5


def test_poses_mean_what_they_say():
    assert pose("arms-up")[J["l_wrist"], 2] > pose("stand")[J["head"], 2]
    assert pose("point-left")[J["l_wrist"], 1] > 0.6
    assert pose("point-right")[J["r_wrist"], 1] < -0.6
    assert pose("bow")[J["head"], 0] > 0.2  # head forward of the feet
    assert pose("wave-up")[J["r_wrist"], 2] > pose("wave-down")[J["r_wrist"], 2]


def test_unknown_pose():
    with pytest.raises(InputError, match="bundled poses"):
        pose("moonwalk")
