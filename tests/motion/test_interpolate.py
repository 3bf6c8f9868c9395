import numpy as np

from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS
from humotion.motion.interpolate import interpolate_missing
from humotion.motion.motion import Motion
from humotion.motion.poses import pose


def test_fills_between_keys_and_keeps_given_bits():
    T = 51
    pos = np.zeros((T, 21, 3), np.float32)
    mask = np.zeros((T, 21), bool)
    pos[0], pos[50] = pose("stand"), pose("arms-up")
    mask[[0, 50]] = True
    w = CANONICAL_JOINTS.index("r_wrist")
    pos[25, w] = [0.3, -0.4, 1.5]
    mask[25, w] = True
    m = interpolate_missing(Motion(pos, 25, CANONICAL, mask=mask))
    assert m.mask.all()
    assert np.array_equal(m.positions[mask], pos[mask])
    z = m.positions[:, CANONICAL_JOINTS.index("l_wrist"), 2]
    assert np.all(np.diff(z) >= -1e-6)  # monotone between two keys (PCHIP does not overshoot)
    assert np.isfinite(m.positions).all()


def test_never_given_joint_takes_the_rest_offset():
    pos = np.zeros((5, 21, 3), np.float32)
    mask = np.zeros((5, 21), bool)
    pos[:, 0] = [1.0, 0.0, 0.95]
    mask[:, 0] = True
    m = interpolate_missing(Motion(pos, 25, CANONICAL, mask=mask))
    head = CANONICAL_JOINTS.index("head")
    np.testing.assert_allclose(m.positions[:, head] - m.positions[:, 0], np.broadcast_to(pose("stand")[head] - pose("stand")[0], (5, 3)), atol=1e-6)
