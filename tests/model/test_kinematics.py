import numpy as np

from humotion.model import kinematics as K
from humotion.motion.canonical import CANONICAL


def _rest(T=10):
    rest = np.zeros((21, 3), np.float32)
    for j, p in enumerate(CANONICAL.parents):
        rest[j] = CANONICAL.offsets[j] + (rest[p] if p >= 0 else 0)
    rest[:, 2] -= rest[:, 2].min()  # feet on the floor
    return np.repeat(rest[None], T, 0)


def test_bone_deviation_is_zero_for_the_clip_itself_and_sees_a_stretched_forearm():
    gt = _rest()
    known = np.ones((10, 21), bool)
    filled = np.zeros((10, 21), bool)
    filled[3:7] = True
    assert K.bone_deviation(gt, gt, known, filled) < 1e-6
    pred = gt.copy()
    wrist = CANONICAL.names.index("r_wrist")
    elbow = CANONICAL.names.index("r_elbow")
    hand = CANONICAL.names.index("r_hand")
    shift = 0.5 * (gt[3:7, wrist] - gt[3:7, elbow])
    pred[3:7, wrist] += shift
    pred[3:7, hand] += shift  # the hand moves with the wrist: only the forearm is stretched
    dev = K.bone_deviation(pred, gt, known, filled)
    assert abs(dev - 0.5 / 20) < 1e-4  # 1 of 20 bones off by 50 %
    assert np.isnan(K.bone_deviation(pred, gt, known, np.zeros_like(filled)))


def test_floor_penetration_counts_frames_with_a_foot_below_2_cm():
    pos = _rest()
    filled = np.ones((10, 21), bool)
    assert K.floor_penetration(pos, filled) == 0.0
    pos[2, K.FEET[0], 2] = -0.03
    pos[4, K.FEET[1], 2] = -0.01  # within the tolerance
    assert K.floor_penetration(pos, filled) == 0.1


def test_acceleration_of_constant_velocity_is_zero():
    pos = _rest()
    pos[:, :, 0] += np.arange(10)[:, None] * 0.02
    filled = np.ones((10, 21), bool)
    assert K.acceleration_mm(pos, filled) < 1e-3
    pos[5, 0, 0] += 0.01
    assert K.acceleration_mm(pos, filled) > 0.0


def test_set_bone_lengths_restores_a_stretched_forearm_and_carries_the_hand():
    """The forearm stretched 50 % in the filled frames: laid at the clip's lengths, every bone is
    the clip's again, the hand moves back with the wrist, the given frames are untouched, and a
    bone with no length (NaN) keeps its drawn one."""
    gt = _rest()
    given = np.zeros((10, 21), bool)
    given[:3] = given[7:] = True
    wrist, elbow, hand = (CANONICAL.names.index(n) for n in ("r_wrist", "r_elbow", "r_hand"))
    pred = gt.copy()
    shift = 0.5 * (gt[3:7, wrist] - gt[3:7, elbow])
    pred[3:7, wrist] += shift
    pred[3:7, hand] += shift
    lengths = np.concatenate([[np.nan], K.bone_lengths(gt[0])])
    fixed = K.set_bone_lengths(pred, lengths, given)
    assert np.allclose(fixed, gt, atol=1e-6)
    assert np.array_equal(fixed[given], pred[given])
    keep = lengths.copy()
    keep[wrist] = np.nan
    kept = K.set_bone_lengths(pred, keep, given)
    assert np.allclose(kept[3:7, wrist], pred[3:7, wrist]) and np.allclose(kept[3:7, hand], pred[3:7, hand])
    assert K.bone_deviation(fixed, gt, np.ones_like(given), ~given) < 1e-6
