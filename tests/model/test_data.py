import numpy as np
import torch

from humotion.model.data import BatchSampler, clip_windows, fit_normalizer, from_tensor, load_windows, to_tensor
from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion

from model_helpers import tiny_config


def _motion(T, fps=30.0):
    pos = np.random.default_rng(0).standard_normal((T, 21, 3)).astype(np.float32)
    return Motion(pos, fps, CANONICAL)


def test_clip_windows_cover_the_clip_end_and_pad_short_clips():
    w = clip_windows(_motion(100, fps=25.0), 25.0, 64, 16, 24)
    assert [p.shape for p, _ in w] == [(64, 21, 3)] * 4  # starts 0, 16, 32 and 36 (the end)
    assert np.array_equal(w[-1][0][-1], _motion(100, fps=25.0).positions[-1])
    short = clip_windows(_motion(40, fps=25.0), 25.0, 64, 16, 24)
    assert len(short) == 1 and np.array_equal(short[0][0][40:], np.repeat(short[0][0][39:40], 24, 0))
    assert clip_windows(_motion(10, fps=25.0), 25.0, 64, 16, 24) == []
    assert len(clip_windows(_motion(90, fps=30.0), 25.0, 64, 16, 24)) == 2  # 75 frames at 25 fps


def test_real_windows_and_batches(tmp_path, shared_data):
    cfg = tiny_config(tmp_path)
    from humotion.model.data import action_labels

    actions = action_labels(cfg["data"])
    assert "walking" in actions and "wave-left-hand" in actions
    ws = load_windows(cfg["data"], "train", actions)
    N = len(ws)
    assert ws.positions.shape == (N, 64, 21, 3) and ws.features.shape == (N, 64, 21, 3)
    assert ws.known.shape == ws.feature_known.shape == (N, 64, 21)
    assert not ws.known[ws.clip_ids == ws.clip_ids[ws.actions == actions.index("wave-left-hand")][0]][:, :, 19].any()  # Bandai: no hands
    again = load_windows(cfg["data"], "train", actions)  # from the cache
    assert np.array_equal(again.features, ws.features)
    norm = fit_normalizer(ws)
    x, m = to_tensor(ws.features, ws.feature_known, norm)
    assert x.shape == m.shape == (N, 63, 64)
    back = from_tensor(x, norm)
    known = ws.feature_known
    assert np.abs(back[known] - ws.features[known]).max() < 1e-5
    s1 = BatchSampler(ws, norm, len(actions), 6, seed=3)
    s2 = BatchSampler(ws, norm, len(actions), 6, seed=3)
    b1, b2 = s1(), s2()
    assert all(torch.equal(u, v) for u, v in zip(b1[:4], b2[:4]))
    x, valid, m, a, idx = b1
    assert x.shape == (6, 63, 64) and a.shape == (6, len(actions))
    assert torch.all(m <= valid) and (m < valid).any()


def test_mirror_label_and_joints():
    from humotion.model.data import MIRROR_JOINTS, canonical_action, mirror_label

    labels = ["wave-left-hand", "wave-right-hand", "walk"]
    assert mirror_label("wave-left-hand", labels) == "wave-right-hand" and mirror_label("walk", labels) == "walk"
    assert CANONICAL.names[MIRROR_JOINTS[CANONICAL.names.index("l_wrist")]] == "r_wrist"
    assert np.array_equal(MIRROR_JOINTS[MIRROR_JOINTS], np.arange(21))
    assert canonical_action("walking", True) == "walk" and canonical_action("walking", False) == "walking"


def test_merged_vocabulary_style_split_speeds_and_augmented_batches(tmp_path, shared_data):
    from humotion.model.data import action_labels

    cfg = tiny_config(tmp_path, data={"datasets": ["cmu", "bandai1"], "merge_synonyms": True,
                                      "holdout_styles": ["old"], "speeds": [0.8, 1.0, 1.2]})
    actions = action_labels(cfg["data"])
    assert "walk" in actions and "walking" not in actions and "running" not in actions
    style = load_windows(cfg["data"], "style", actions)
    test = load_windows(cfg["data"], "test", actions)
    train = load_windows(cfg["data"], "train", actions, augment=True)
    plain = load_windows(cfg["data"], "train", actions)
    assert set(np.unique(style.datasets)) == {1}  # bandai1 only
    assert len(train) > len(plain)  # the 0.8x and 1.2x windows
    assert len(test) > 0
    norm = fit_normalizer(plain)
    s = BatchSampler(plain, norm, len(actions), 16, seed=0, aug={"mirror": 1.0, "bone_scale": 0.1}, labels=actions)
    x, valid, m, a, idx = s()
    ref_x, ref_valid = to_tensor(plain.features[idx], plain.feature_known[idx], norm)
    feats = from_tensor(x, norm)
    ref = from_tensor(ref_x, norm)
    from humotion.model.data import MIRROR_JOINTS

    mirrored = ref[:, :, MIRROR_JOINTS] * np.array([1.0, -1.0, 1.0])
    k = ref_valid.numpy().transpose(0, 2, 1).reshape(16, 64, 21, 3)[:, :, MIRROR_JOINTS] > 0
    ratio = feats[k].reshape(-1) / np.where(np.abs(mirrored[k]) > 1e-3, mirrored[k], np.nan)
    assert 0.89 < np.nanmin(ratio) and np.nanmax(ratio) < 1.11  # mirrored, then scaled by 1 +- 0.1
    assert not np.allclose(np.nanmin(ratio), np.nanmax(ratio), atol=1e-3)
    assert s.height.shape == (16,) and (s.height > 0.5).all()


def test_short_prefixes_are_drawn(tmp_path, shared_data):
    from humotion.model.data import action_labels

    cfg = tiny_config(tmp_path)
    actions = action_labels(cfg["data"])
    ws = load_windows(cfg["data"], "train", actions)
    s = BatchSampler(ws, fit_normalizer(ws), len(actions), 32, seed=0, aug={"short_prefix": 1.0})
    _, valid, m, _, _ = s()
    given_frames = (m.sum(dim=1) > 0).sum(dim=1)
    assert given_frames.max() <= 5
