import numpy as np

from humotion.sim.retime import segment_factors, stretch


def test_stretch_slows_a_segment_and_keeps_ends(sim, leaning):
    q = sim.model_qpos(leaning)
    T = len(q)
    mask = np.zeros(T, bool)
    mask[T // 3: T // 2] = True
    f = segment_factors(T, leaning.fps, mask, 2.0, 0.1)
    assert f.min() == 1.0 and f.max() == 2.0
    out = stretch(sim.model, q, leaning.fps, f)
    assert len(out) == int(np.floor(f.sum())) + 1 > T
    assert np.allclose(out[0], q[0])
    assert np.allclose(np.linalg.norm(out[:, 3:7], axis=1), 1.0)
    assert np.allclose(out[-1], q[-1], atol=0.05)


def test_uniform_stretch_of_two_doubles_frames(sim, standing):
    q = sim.model_qpos(standing)
    out = stretch(sim.model, q, standing.fps, np.full(len(q) - 1, 2.0))
    assert len(out) == 2 * (len(q) - 1) + 1


def test_source_times_map_back_to_the_original():
    from humotion.sim.retime import source_times

    f = np.array([1.0, 2.0, 1.0])  # 4 frames -> new frames at 0..4
    t = source_times(f, 10.0, 5)
    assert np.allclose(t, [0.0, 0.1, 0.15, 0.2, 0.3])
