"""Planted feet: keys that leave a foot in place hold it still in between; keys stay exact,
thigh and shin keep their lengths, the knee keeps its bend."""

import numpy as np
import pytest

from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS
from humotion.motion.feet import plant_feet, planted_intervals, two_bone_knee
from humotion.motion.motion import Motion
from humotion.motion.poses import pose

J = {n: i for i, n in enumerate(CANONICAL_JOINTS)}


def _keys(frames=41, step_left_at=None):
    """Stand keys at frames 0, 20, 40; optionally the left foot 10 cm forward in the last."""
    pos = np.zeros((frames, 21, 3), np.float32)
    mask = np.zeros((frames, 21), bool)
    for f in (0, 20, 40):
        pos[f] = pose("stand")
        mask[f] = True
    if step_left_at is not None:
        for j in ("l_knee", "l_ankle", "l_toe"):
            pos[step_left_at, J[j], 0] += 0.10
    return Motion(pos, 20.0, CANONICAL, mask=mask)


def _drifting(keys, rng):
    """A 'model output': the keys exact, the feet drifting and hovering in between."""
    p = np.repeat(pose("stand")[None], keys.num_frames, axis=0).astype(np.float32)
    wobble = np.sin(np.linspace(0, 6 * np.pi, keys.num_frames))[:, None] * 0.03
    for j in ("l_ankle", "l_toe", "r_ankle", "r_toe"):
        p[:, J[j], 2] += np.abs(wobble[:, 0])
        p[:, J[j], 0] += rng.normal(scale=0.01, size=keys.num_frames)
    p[keys.mask] = keys.positions[keys.mask]
    return Motion(p, keys.fps, CANONICAL, mask=keys.mask.copy())


def test_intervals_span_keys_that_keep_the_foot_in_place():
    planted = planted_intervals(_keys(step_left_at=40))
    assert planted[:21, 0].all() and not planted[21:40, 0].any()  # left steps between the last keys
    assert planted[:, 1].all()  # right stays put through all three keys


def test_planted_feet_hold_still_and_keys_stay_exact(rng=np.random.default_rng(0)):
    keys = _keys()
    m = _drifting(keys, rng)
    out = plant_feet(m, planted_intervals(keys))
    for j in ("l_ankle", "l_toe", "r_ankle", "r_toe"):
        np.testing.assert_allclose(out.positions[:, J[j]], np.repeat(keys.positions[:1, J[j]], keys.num_frames, 0),
                                   atol=1e-6)
    np.testing.assert_array_equal(out.positions[keys.mask], keys.positions[keys.mask])
    for hip, knee, ankle in (("l_hip", "l_knee", "l_ankle"), ("r_hip", "r_knee", "r_ankle")):
        thigh = np.linalg.norm(out.positions[:, J[knee]] - out.positions[:, J[hip]], axis=1)
        shin = np.linalg.norm(out.positions[:, J[ankle]] - out.positions[:, J[knee]], axis=1)
        assert np.ptp(thigh) < 1e-5 and np.ptp(shin) < 1e-5
    assert np.abs(m.positions[:, J["l_ankle"], 2] - keys.positions[0, J["l_ankle"], 2]).max() > 0.02  # it did drift


def test_unplanted_frames_are_left_alone():
    keys = _keys(step_left_at=40)
    m = _drifting(keys, np.random.default_rng(1))
    out = plant_feet(m, planted_intervals(keys))
    np.testing.assert_array_equal(out.positions[22:39, J["l_ankle"]], m.positions[22:39, J["l_ankle"]])


def test_two_bone_knee_keeps_lengths_and_bend_direction():
    hip = np.array([[0.0, 0.0, 1.0]] * 3)
    ankle = np.array([[0.0, 0.0, 0.2], [0.1, 0.0, 0.3], [0.0, 0.0, 0.0]])  # the last out of reach
    knee_hint = np.array([[0.15, 0.0, 0.6]] * 3)
    k = two_bone_knee(hip, ankle, knee_hint, 0.42, 0.42)
    np.testing.assert_allclose(np.linalg.norm(k - hip, axis=1), 0.42, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(ankle[:2] - k[:2], axis=1), 0.42, atol=1e-9)
    assert (k[:2, 0] > ankle[:2, 0] * 0.5 + 0.05).all()  # bent forward, towards the hint
    np.testing.assert_allclose(k[2], [0.0, 0.0, 0.58], atol=1e-6)  # out of reach: straight, towards the ankle


def test_bad_input_is_refused():
    keys = _keys()
    with pytest.raises(ValueError, match="planted must be"):
        plant_feet(_drifting(keys, np.random.default_rng(2)), np.zeros((3, 2), bool))
    with pytest.raises(ValueError, match="canonical"):
        plant_feet(Motion(keys.positions[:, :3], keys.fps, _three_joints()), np.zeros((keys.num_frames, 2), bool))


def _three_joints():
    from humotion.motion.skeleton import Skeleton

    return Skeleton(("a", "b", "c"), np.array([-1, 0, 1]), np.zeros((3, 3)))
