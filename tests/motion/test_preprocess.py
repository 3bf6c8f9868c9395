import numpy as np

from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion
from humotion.motion.preprocess import Normalizer, resample, windows


def _ramp(T=121, fps=120.0):
    pos = np.zeros((T, 21, 3), np.float32)
    pos[:, :, 0] = np.arange(T)[:, None] / fps  # x = t seconds
    return Motion(pos, fps, CANONICAL)


def test_resample_keeps_time():
    m = resample(_ramp(), 25.0)
    assert m.fps == 25.0 and m.num_frames == 26
    np.testing.assert_allclose(m.positions[:, 0, 0], np.arange(26) / 25.0, atol=1e-6)


def test_resample_mask_is_conservative():
    m = _ramp(T=13, fps=30.0)
    m.mask[5, 3] = False
    r = resample(m, 25.0)
    t = np.arange(r.num_frames) * 30.0 / 25.0
    blends_5 = (np.floor(t) == 5) | ((np.floor(t) == 4) & (t % 1 > 0))
    assert not r.mask[blends_5, 3].any()
    assert r.mask[~blends_5, 3].all()


def test_windows():
    w = windows(_ramp(T=200), length=64, stride=32)
    assert len(w) == 5 and all(x.num_frames == 64 for x in w)
    assert w[1].positions[0, 0, 0] == np.float32(32 / 120.0)


def test_normalizer_round_trip(tmp_path):
    x = np.random.default_rng(0).normal(3.0, 2.0, size=(50, 64, 9)).astype(np.float32)
    n = Normalizer.fit(x)
    assert abs(n.normalize(x).mean()) < 0.05 and abs(n.normalize(x).std() - 1) < 0.05
    n.save(tmp_path / "norm.json")
    m = Normalizer.load(tmp_path / "norm.json")
    np.testing.assert_allclose(m.denormalize(m.normalize(x)), x, atol=1e-5)
