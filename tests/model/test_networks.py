import numpy as np
import torch

from humotion.model.networks import MotionCVAE, MotionDiscriminator, SkeletonClassifier, skeleton_partitions
from humotion.motion.canonical import CANONICAL


def _batch(B=3, A=5, T=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(B, 63, T, generator=g)
    m = (torch.rand(B, 63, T, generator=g) > 0.5).float()
    a = torch.eye(A)[torch.randint(0, A, (B,), generator=g)]
    return x, m, a


def test_cvae_shapes():
    net = MotionCVAE(channels=16, latent_channels=4, num_actions=5)
    x, m, a = _batch()
    out = net(x, m, torch.ones_like(m), a)
    assert out["gen"].shape == out["rec"].shape == (3, 63, 64)
    assert out["mu_p"].shape == out["mu_q"].shape == (3, 4, 8)
    assert net.generate(x, m, a).shape == (3, 63, 64)


def test_generate_keeps_given_values_exactly():
    net = MotionCVAE(channels=16, latent_channels=4, num_actions=5).eval()
    x, m, a = _batch()
    y = net.generate(x, m, a, torch.Generator().manual_seed(1))
    given = m > 0.5
    assert torch.equal(y[given], x[given])
    assert not torch.equal(y[~given], x[~given])


def test_generate_is_seeded_and_diverse():
    net = MotionCVAE(channels=16, latent_channels=4, num_actions=0).eval()
    x, m, _ = _batch()
    y1 = net.generate(x, m, None, torch.Generator().manual_seed(1))
    y2 = net.generate(x, m, None, torch.Generator().manual_seed(1))
    y3 = net.generate(x, m, None, torch.Generator().manual_seed(2))
    assert torch.equal(y1, y2)
    assert not torch.equal(y1, y3)


def test_discriminator_outputs_scores_and_features():
    d = MotionDiscriminator(63, 8, num_actions=5)
    x, _, a = _batch()
    score, feats = d(x, a)
    assert score.shape == (3, 1, 8)
    assert len(feats) == 4


def test_skeleton_partitions_are_row_normalised_tree_links():
    A = skeleton_partitions(CANONICAL.parents)
    assert A.shape == (3, 21, 21)
    assert np.allclose(A.sum(axis=(0, 2)), 1.0)
    # joint 6 (l_elbow) gathers from its parent 5 (l_shoulder) and its child 7 (l_wrist)
    assert A[1, 6, 5] > 0 and A[2, 6, 7] > 0 and A[1, 6, 7] == 0


def test_classifier_logits_and_features():
    c = SkeletonClassifier(CANONICAL.parents, 5, channels=8)
    x, _, _ = _batch()
    assert c(x).shape == (3, 5)
    assert c.features(x).shape == (3, 16)


def test_interpolate_given_lines_between_given_frames_and_holds_outside():
    from humotion.model.networks import interpolate_given

    x = torch.zeros(1, 2, 7)
    m = torch.zeros(1, 2, 7)
    x[0, 0, 2], x[0, 0, 5], m[0, 0, [2, 5]] = 4.0, 10.0, 1.0
    out = interpolate_given(x, m)
    assert torch.allclose(out[0, 0], torch.tensor([4.0, 4, 4, 6, 8, 10, 10]))
    assert torch.equal(out[0, 1], torch.zeros(7))  # never given


def test_residual_model_starts_as_the_interpolation_and_guidance_mixes_two_decodings():
    from humotion.model.networks import MotionCVAE, interpolate_given

    torch.manual_seed(0)
    net = MotionCVAE(features=63, channels=16, latent_channels=4, levels=3, num_actions=3, embed_dim=8,
                     concat_condition=False, residual=True).eval()
    x = torch.randn(2, 63, 64)
    m = torch.zeros(2, 63, 64)
    m[:, :, :10] = 1.0
    a = torch.eye(3)[:2]
    out = net.generate(x, m, a, torch.Generator().manual_seed(0), raw=True)
    assert torch.allclose(out, interpolate_given(x * m, m), atol=1e-6)
    torch.nn.init.normal_(net.decoder.out.weight, std=0.1)
    for name, p in net.decoder.named_parameters():
        if "to_gamma_beta.2" in name:  # a fresh AAM ignores the label (identity start)
            torch.nn.init.normal_(p, std=0.1)
    feats, mu, lv = net.prior(x, m)
    z = mu
    cond = net.decode(z, feats, x, m, a)
    null = net.decode(z, feats, x, m, torch.zeros_like(a))
    guided = net.decode(z, feats, x, m, a, guidance=3.0)
    assert torch.allclose(guided, null + 3.0 * (cond - null), atol=1e-5)
    assert not torch.allclose(cond, null)
