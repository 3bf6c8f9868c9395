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
