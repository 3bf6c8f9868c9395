import torch

from humotion.model.layers import ActionAdaptiveModulation, SelfCrossAttention, sinusoidal_embedding


def test_sinusoidal_embedding_shape_and_values():
    pe = sinusoidal_embedding(10, 8)
    assert pe.shape == (8, 10)
    assert torch.allclose(pe[0], torch.sin(torch.arange(10.0)))
    assert torch.allclose(pe[1], torch.cos(torch.arange(10.0)))


def test_aam_is_per_frame_and_depends_on_action():
    torch.manual_seed(0)
    aam = ActionAdaptiveModulation(6, num_actions=3, embed_dim=8)
    for p in aam.to_gamma_beta[-1].parameters():  # leave the identity start
        torch.nn.init.normal_(p)
    h = torch.randn(2, 6, 12)
    a0 = torch.eye(3)[[0, 0]]
    a1 = torch.eye(3)[[1, 1]]
    y0, y1 = aam(h, a0), aam(h, a1)
    assert y0.shape == h.shape
    assert not torch.allclose(y0, y1)
    # the modulation varies along time even for a constant normalised input (positional embedding)
    gamma_beta = aam.to_gamma_beta(aam.embed(a0)[:, :, None] + sinusoidal_embedding(12, 8)[None])
    assert gamma_beta.std(dim=2).mean() > 0


def test_aam_normalisation_is_parameter_free_instance_norm():
    aam = ActionAdaptiveModulation(4, num_actions=2)
    h = torch.randn(3, 4, 16) * 5 + 2
    y = aam(h, torch.eye(2)[[0, 1, 0]])  # zero-initialised gamma/beta: plain instance norm
    assert torch.allclose(y.mean(dim=2), torch.zeros(3, 4), atol=1e-5)
    assert not any(p.requires_grad for p in aam.norm.parameters())


def test_no_action_mode_uses_affine_norm_and_ignores_labels():
    aam = ActionAdaptiveModulation(4, num_actions=0)
    h = torch.randn(2, 4, 8)
    assert torch.equal(aam(h, None), aam(h, torch.ones(2, 3)))


def test_self_cross_attention_uses_encoder_features():
    torch.manual_seed(0)
    att = SelfCrossAttention(8, heads=4)
    h = torch.randn(2, 8, 10)
    e1, e2 = torch.randn(2, 8, 10), torch.randn(2, 8, 10)
    assert att(h, e1).shape == (2, 8, 10)
    assert not torch.allclose(att(h, e1), att(h, e2))
