import numpy as np
import pytest

from humotion.errors import ModelError
from humotion.model import load_model
from humotion.model.sampling import blend_residuals, read_partial, smooth_synthesized
from humotion.motion.canonical import CANONICAL
from humotion.motion.datasets import index_clips, load_clip
from humotion.motion.masks import completion_mask, random_task_mask
from humotion.motion.motion import Motion
from humotion.motion.preprocess import resample


@pytest.fixture(scope="module")
def walk(shared_data):
    clip = next(c for c in index_clips(shared_data, datasets=("bandai2",)) if c.action == "walk")
    return resample(load_clip(clip), 25.0)


def _partial(motion, mask):
    pos = np.where(mask[..., None], motion.positions, 0.0)
    return Motion(pos, motion.fps, CANONICAL, action=motion.action, mask=mask)


def test_sample_shapes_and_world_frame(tiny_models, walk):
    model = load_model(tiny_models["cvae"])
    assert model.fps == 25.0 and "walk" in model.actions
    m = walk.slice(0, 64)
    mask = completion_mask(64, 21, 30) & m.mask
    out = model.sample(_partial(m, mask), n=4, action="walk", seed=0)
    assert len(out) == 4
    for s in out:
        assert s.positions.shape == (64, 21, 3) and s.positions.dtype == np.float32
        assert s.skeleton == CANONICAL and s.mask.all() and np.isfinite(s.positions).all()
        assert s.action == "walk"
    # the synthesized gap stays near the given pelvis path (world frame kept)
    assert np.linalg.norm(out[0].positions[30, 0] - m.positions[30, 0]) < 1.5


@pytest.mark.parametrize("T", [40, 64, 150])
def test_given_values_are_kept_to_the_bit(tiny_models, walk, T):
    model = load_model(tiny_models["noaction"])
    m = walk.slice(0, T)
    assert m.num_frames == T
    mask = random_task_mask(np.random.default_rng(T), T, 21) & m.mask
    partial = _partial(m, mask)
    for s in model.sample(partial, n=2, seed=1):
        assert s.positions.shape == (T, 21, 3)
        assert np.array_equal(s.positions[mask], partial.positions[mask])  # bit for bit


def test_save_load_identical_samples_for_a_seed(tiny_models, walk):
    partial = _partial(walk.slice(0, 64), completion_mask(64, 21, 30) & walk.mask[:64])
    a = load_model(tiny_models["cvae"]).sample(partial, n=3, action="run", seed=5)
    b = load_model(tiny_models["cvae"]).sample(partial, n=3, action="run", seed=5)
    c = load_model(tiny_models["cvae"]).sample(partial, n=3, action="run", seed=6)
    assert all(np.array_equal(x.positions, y.positions) for x, y in zip(a, b))
    assert not np.array_equal(a[0].positions, c[0].positions)
    assert not np.array_equal(a[0].positions, a[1].positions)  # n draws differ


def test_action_changes_the_sample(tiny_models, walk):
    model = load_model(tiny_models["cvae"])
    partial = _partial(walk.slice(0, 64), completion_mask(64, 21, 54, start=10) & walk.mask[:64])
    a = model.sample(partial, action="walk", seed=0)[0]
    b = model.sample(partial, action="wave-left-hand", seed=0)[0]
    assert not np.array_equal(a.positions, b.positions)


def test_clear_errors(tiny_models, walk, tmp_path):
    model = load_model(tiny_models["cvae"])
    partial = _partial(walk.slice(0, 64), completion_mask(64, 21, 30) & walk.mask[:64])
    with pytest.raises(ModelError, match="unknown action label 'moonwalk'"):
        model.sample(partial, action="moonwalk")
    bad = partial.copy()
    bad.mask = np.ones((64, 20), bool)
    with pytest.raises(ModelError, match="mask has shape"):
        model.sample(bad)
    with pytest.raises(ModelError, match="fps"):
        model.sample(Motion(partial.positions, 30.0, CANONICAL, mask=partial.mask))
    with pytest.raises(ModelError, match="n must be"):
        model.sample(partial, n=0)
    with pytest.raises(ModelError, match="not found"):
        load_model(tmp_path / "nope.pt")
    with pytest.raises(ModelError, match="not a CVAE"):
        load_model(tiny_models["classifier"])


def test_blend_residuals_meets_given_frames_continuously():
    T = 20
    given = np.zeros((T, 2, 3), np.float32)
    pred = np.ones((T, 2, 3), np.float32)
    mask = np.zeros((T, 2), bool)
    mask[[0, 19], 0] = True
    out = blend_residuals(pred, given, mask)
    assert np.allclose(out[:, 0], 0.0, atol=1e-6)  # a constant offset is removed everywhere
    assert np.array_equal(out[:, 1], pred[:, 1])  # a joint never given is left alone


def _accel(x):
    return np.abs(np.diff(x, 2, axis=-3)).mean()


def test_smooth_synthesized_lowers_jitter_and_meets_given_frames():
    rng = np.random.default_rng(3)
    T = 40
    t = np.linspace(0, 1, T, dtype=np.float32)
    truth = np.stack([np.sin(3 * t), t, t ** 2], -1)[:, None].repeat(2, 1)  # (T, 2, 3)
    mask = np.zeros((T, 2), bool)
    mask[:10] = mask[30:] = True
    pred = (truth + 0.02 * rng.standard_normal((3, T, 2, 3))).astype(np.float32)
    out = smooth_synthesized(pred, truth, mask, sigma=1.5)
    assert out.shape == pred.shape and out.dtype == np.float32
    assert np.allclose(out[:, mask], np.repeat(truth[mask][None], 3, 0), atol=1e-5)  # meets the given entries
    gap = slice(10, 30)
    assert _accel(out[:, gap]) < 0.5 * _accel(pred[:, gap])
    assert np.abs(out[:, gap] - truth[gap]).mean() < np.abs(pred[:, gap] - truth[gap]).mean()
    assert smooth_synthesized(pred, truth, mask, 0.0) is pred


def test_the_model_smooths_its_synthesized_frames(tiny_models, walk):
    """The synthesized gap is low-passed (``MotionModel.smoothing``): smoother than the
    network's own frames, the given entries still kept to the bit."""
    model = load_model(tiny_models["cvae"])
    assert model.smoothing > 0
    m = walk.slice(0, 64)
    mask = completion_mask(64, 21, 30) & m.mask
    partial = _partial(m, mask)
    smooth = np.stack([s.positions for s in model.sample(partial, n=4, action="walk", seed=2)])
    model.smoothing = 0.0
    rough = np.stack([s.positions for s in model.sample(partial, n=4, action="walk", seed=2)])
    gap = ~mask.all(axis=1)
    assert _accel(smooth[:, gap]) < 0.8 * _accel(rough[:, gap])
    assert np.array_equal(smooth[:, mask], rough[:, mask])


def test_read_partial_npz(tmp_path, walk):
    m = walk.slice(0, 30)
    mask = np.zeros((30, 21), bool)
    mask[:5] = True
    path = tmp_path / "p.npz"
    np.savez(path, positions=m.positions, mask=mask, fps=25.0)
    p = read_partial(path)
    assert p.num_frames == 30 and np.array_equal(p.mask, mask) and np.all(p.positions[~mask] == 0)


def test_blend_residuals_equals_per_joint_interpolation():
    rng = np.random.default_rng(0)
    T, J = 30, 4
    pred, given = rng.standard_normal((2, T, J, 3)).astype(np.float32), rng.standard_normal((T, J, 3)).astype(np.float32)
    mask = rng.random((T, J)) < 0.3
    mask[:, 3] = False
    out = blend_residuals(pred, given, mask)
    t = np.arange(T)
    for j in range(3):
        g = np.flatnonzero(mask[:, j])
        for k in range(3):
            ref = pred[1, :, j, k] + np.interp(t, g, given[g, j, k] - pred[1, g, j, k])
            assert np.allclose(out[1, :, j, k], ref, atol=1e-5)
    assert np.allclose(out[:, :, 3], pred[:, :, 3])


def test_unconditional_sampling_with_nothing_given(tiny_models):
    model = load_model(tiny_models["cvae"])
    empty = Motion(np.zeros((64, 21, 3), np.float32), 25.0, CANONICAL, mask=np.zeros((64, 21), bool))
    out = model.sample(empty, n=2, action="run", seed=0)
    assert out[0].positions.shape == (64, 21, 3) and np.isfinite(out[0].positions).all()


def test_temperature_spreads_the_draws_and_keeps_the_given_values(walk):
    """The bundled model: temperature 3 (what humotion plan uses) gives more varied candidates."""
    from humotion.errors import InputError

    model = load_model()
    m = walk.slice(0, 64)
    mask = completion_mask(64, 21, 30) & m.mask
    partial = _partial(m, mask)

    def spread(temperature):
        out = np.stack([s.positions for s in model.sample(partial, n=6, seed=0, temperature=temperature)])
        gap = ~mask[:, 0]
        return np.linalg.norm(out[:, None] - out[None], axis=-1)[:, :, gap].mean()

    assert spread(3.0) > 1.5 * spread(1.0)
    for s in model.sample(partial, n=2, seed=0, temperature=3.0):
        assert np.array_equal(s.positions[mask], partial.positions[mask])
    with pytest.raises(InputError, match="temperature"):
        model.sample(partial, n=1, temperature=0.0)


def test_guidance_is_checked_and_one_is_the_plain_model(tiny_models, walk):
    from humotion.errors import InputError

    model = load_model(tiny_models["cvae"])
    partial = _partial(walk.slice(0, 64), completion_mask(64, 21, 40) & walk.mask[:64])
    a = model.sample(partial, n=2, action="walk", seed=3)
    b = model.sample(partial, n=2, action="walk", seed=3, guidance=1.0)
    c = model.sample(partial, n=2, action="walk", seed=3, guidance=4.0)
    assert np.array_equal(a[0].positions, b[0].positions)
    assert not np.array_equal(a[0].positions, c[0].positions)
    with pytest.raises(InputError, match="guidance"):
        model.sample(partial, guidance=float("nan"))


def test_the_bundled_checkpoint_is_the_issue_12_recipe_and_its_draws_differ(walk):
    """The bundled CVAE: a correction to the interpolation, trained with label dropout (so
    guidance has a no-label branch), on merged synonyms, with the data's bone lengths; its
    latent is alive: two draws of one completion differ by centimetres, not the old model's 2 mm."""
    model = load_model()
    assert model.net.residual and model.knows_no_label and model.fit_body
    assert model.label("walking") == "walk" and "walking" not in model.actions
    partial = _partial(walk.slice(0, 64), completion_mask(64, 21, 30) & walk.mask[:64])
    out = model.sample(partial, n=8, seed=0, action="walk")
    P = np.stack([o.positions for o in out])
    assert np.isfinite(P).all()
    gap = ~partial.mask
    spread = np.linalg.norm(P[:, None, gap] - P[None, :, gap], axis=-1).mean()
    assert spread > 0.01, spread


def test_a_merged_vocabulary_model_takes_either_spelling(tiny_models, walk):
    """A model trained on merged synonyms (``data.merge_synonyms``: CMU's ``walking`` is Bandai's
    ``walk``) takes a keyframe file's or a user's ``walking`` as its ``walk``; one trained without
    keeps the spellings apart."""
    import torch

    model = load_model(tiny_models["cvae"])  # trained on both spellings, as two labels
    assert not torch.equal(model.action_code("walking"), model.action_code("walk"))
    model.config["data"]["merge_synonyms"] = True
    assert model.label("walking") == "walk" and model.label("bow") == "bow"
    assert torch.equal(model.action_code("walking"), model.action_code("walk"))
    partial = _partial(walk.slice(0, 64), completion_mask(64, 21, 40) & walk.mask[:64])
    a = model.sample(partial, n=1, action="walking", seed=1)[0]
    b = model.sample(partial, n=1, action="walk", seed=1)[0]
    assert a.action == "walk" and np.array_equal(a.positions, b.positions)


def test_keys_on_another_body_are_sampled_on_the_models_and_carried_back(tiny_models, walk):
    """A performer 1.3x the training data's size: the model samples the keys carried onto its
    own bones (its checkpoint stores the data's lengths; BodyFit) and the draws are carried back
    onto the performer's, the given entries blended in and kept to the bit."""
    from humotion.model.proportions import BodyFit
    from humotion.model.sampling import blend_residuals

    model = load_model(tiny_models["cvae"])
    assert model.bone_lengths is not None and model.fit_body
    big = walk.slice(0, 64)
    big.positions = (big.positions * 1.3).astype(np.float32)
    partial = _partial(big, completion_mask(64, 21, 40) & big.mask[:64])
    fitted = np.stack([o.positions for o in model.sample(partial, n=2, seed=4)])
    assert np.array_equal(fitted[:, partial.mask], np.repeat(partial.positions[partial.mask][None], 2, 0))

    model.fit_body = False
    fit = BodyFit.between(partial.positions, partial.mask, model.bone_lengths)
    on_model = _partial(big, partial.mask)
    on_model.positions = fit.to_model(partial.positions, partial.mask)
    drawn = np.stack([o.positions for o in model.sample(on_model, n=2, seed=4)])
    expected = blend_residuals(fit.to_user(drawn), partial.positions, partial.mask)
    gap = ~partial.mask
    assert np.allclose(fitted[:, gap], expected[:, gap], atol=1e-4)
    unfitted = np.stack([o.positions for o in model.sample(partial, n=2, seed=4)])
    assert np.abs(unfitted[:, gap] - fitted[:, gap]).max() > 1e-3  # the model saw another body


@pytest.mark.parametrize("T", [1, 63, 64, 65, 76, 101, 126, 300, 1000])
def test_windows_cover_the_motion_overlap_and_end_at_its_last_frame(T):
    """As few windows as cover T frames with >= OVERLAP frames shared, spread evenly, the last
    ending at frame T: a window that stopped short of the next key let the pelvis wander (the
    G1's arms-up-down drifted 10 cm over planted feet and fell)."""
    from humotion.model.sampling import OVERLAP, window_starts

    W = 64
    starts = window_starts(T, W)
    assert starts[0] == 0 and starts == sorted(starts)
    if T <= W:
        assert starts == [0]
        return
    assert starts[-1] + W == T
    assert all(b - a <= W - OVERLAP for a, b in zip(starts, starts[1:]))
    assert len(starts) == int(np.ceil((T - OVERLAP) / (W - OVERLAP)))
