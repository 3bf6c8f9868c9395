import numpy as np

from humotion.model.features import PELVIS, anchor, fill_pelvis, from_features, heading, to_features
from humotion.motion.canonical import CANONICAL


def _walk(T=20, yaw=0.7, seed=0):
    """A rest-pose figure walking 1 m/s along its facing direction ``yaw``, swaying."""
    rng = np.random.default_rng(seed)
    rest = np.zeros((21, 3))
    for j, p in enumerate(CANONICAL.parents):
        rest[j] = CANONICAL.offsets[j] + (rest[p] if p >= 0 else 0)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    t = np.arange(T) / 25.0
    pos = rest[None] + 0.01 * rng.standard_normal((T, 21, 3))
    pos[:, :, 0] += t[:, None]
    pos = pos @ R.T + np.array([3.0, -2.0, 0.0])
    return pos.astype(np.float32)


def test_heading_of_rest_pose_is_zero():
    rest = _walk(T=1, yaw=0.0)[0]
    assert abs(heading(rest)) < 0.1
    assert abs(heading(_walk(T=1, yaw=0.7)[0]) - 0.7) < 0.1


def test_round_trip_is_exact_to_float_precision():
    pos = _walk()
    mask = np.ones(pos.shape[:2], bool)
    fr = anchor(pos, mask)
    for mode in ("velocity", "position"):
        f, known = to_features(pos, mask, fr, root=mode)
        assert known.all()
        assert np.abs(from_features(f, fr, root=mode) - pos).max() < 1e-5


def test_features_do_not_depend_on_world_position_or_heading():
    mask = np.ones((20, 21), bool)
    a, b = _walk(yaw=0.0), _walk(yaw=2.0)
    fa, _ = to_features(a, mask, anchor(a, mask), root="position")
    fb, _ = to_features(b, mask, anchor(b, mask), root="position")
    assert np.abs(fa - fb).max() < 0.05  # same up to the noise's rotation
    assert np.allclose(fa[0, PELVIS], 0.0, atol=1e-6)
    assert fa[-1, PELVIS, 0] > 0.7  # walked forward (+x) about 0.76 m


def test_joint_known_only_with_its_pelvis():
    pos = _walk()
    mask = np.ones(pos.shape[:2], bool)
    mask[5, PELVIS] = False
    mask[7, 3] = False
    _, known = to_features(pos, mask, anchor(pos, mask))
    assert not known[5].any() and not known[7, 3] and known[7, 4]


def test_without_root_the_pelvis_path_is_interpolated():
    pos = _walk()
    mask = np.zeros(pos.shape[:2], bool)
    mask[[0, 19]] = True
    path = fill_pelvis(pos, mask)
    assert np.allclose(path[[0, 19]], pos[[0, 19], PELVIS])
    assert np.allclose(path[10], pos[0, PELVIS] + (pos[19, PELVIS] - pos[0, PELVIS]) * 10 / 19, atol=1e-5)
    fr = anchor(pos, mask)
    f, known = to_features(pos, mask, fr, root=False)
    assert known[:, PELVIS].all() and np.all(f[:, PELVIS] == 0)
    back = from_features(f, fr, root=False, pelvis=pos[:, PELVIS])
    assert np.abs(back[mask] - pos[mask]).max() < 1e-5


def test_root_velocity_mode_round_trip_anchored_at_first_given_pelvis():
    pos = _walk(T=30)
    mask = np.ones(pos.shape[:2], bool)
    mask[:5, PELVIS] = False
    fr = anchor(pos, mask)
    assert fr.t0 == 5 and np.allclose(fr.origin, pos[5, PELVIS])
    f, known = to_features(pos, mask, fr, root="velocity")
    assert not known[:6, PELVIS].any() and known[6:, PELVIS].all()  # a velocity needs both frames
    assert abs(f[6:, PELVIS, 0].mean() - 1 / 25) < 0.005  # 1 m/s forward
    full, _ = to_features(pos, np.ones_like(mask), fr, root="velocity")
    assert np.abs(from_features(full, fr, root="velocity") - pos).max() < 1e-5
