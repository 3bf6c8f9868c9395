import math

import torch

from humotion.model import losses as L


def test_kl_of_identical_gaussians_is_zero_and_positive_otherwise():
    mu, lv = torch.randn(4, 3, 8), torch.randn(4, 3, 8)
    assert L.kl_gaussians(mu, lv, mu, lv).abs() < 1e-6
    assert L.kl_gaussians(mu, lv, mu + 1, lv) > 0


def test_kl_matches_closed_form():
    # KL(N(1, 1) || N(0, 4)) = log 2 + (1 + 1) / 8 - 1/2
    kl = L.kl_gaussians(torch.ones(1), torch.zeros(1), torch.zeros(1), torch.full((1,), math.log(4.0)))
    assert abs(kl.item() - (math.log(2) + 2 / 8 - 0.5)) < 1e-6


def test_smooth_prior_sigma_grows_with_missing_ratio():
    s = L.sigma_of_missing(torch.tensor([0.0, 0.5, 1.0]), 0.1)
    assert torch.allclose(s, torch.tensor([0.1, 0.55, 1.0]))
    mu, lv = torch.zeros(3, 2, 4), torch.zeros(3, 2, 4)  # q = N(0, 1)
    per_sample = [L.kl_to_smooth_prior(mu[i:i + 1], lv[i:i + 1], s[i:i + 1]).item() for i in range(3)]
    assert per_sample[0] > per_sample[1] > per_sample[2] == 0.0


def test_masked_l1_ignores_unweighted_entries():
    pred, target = torch.zeros(2, 3), torch.ones(2, 3)
    w = torch.tensor([[1.0, 0, 0], [0, 0, 0]])
    assert L.masked_l1(pred, target, w) == 1.0
    pred[0, 1:] = 100.0
    assert L.masked_l1(pred, target, w) == 1.0


def test_lsgan_and_objective():
    assert L.lsgan_generator(torch.ones(3)) == 0
    assert L.lsgan_discriminator(torch.ones(3), torch.zeros(3)) == 0
    terms = {k: torch.tensor(1.0) for k in ("kl_g", "kl_p", "ad_r", "ad_g", "m_r", "m_g", "c")}
    lam = {"lambda_kl": 20, "lambda_ad": 1, "lambda_m": 20, "lambda_c": 1, "mu": 0.5}
    assert L.generator_objective(terms, lam) == 20 * 2 + 2 + 20 * 2 + 1
    lam["mu"] = 1.0  # reconstructive path only
    assert L.generator_objective(terms, lam) == 20 * 2 + 2 + 20 * 2 + 1


def test_classification_l1():
    a = torch.tensor([[1.0, 0.0]])
    b = torch.tensor([[0.0, 1.0]])
    assert L.classification_l1(a, b) == 2.0


def test_free_bits_clamp_each_channel_and_report_the_raw_sum():
    kl = torch.zeros(2, 3, 4)
    kl[:, 0] = 1.0  # channel 0: 4 nats per sample; channels 1, 2: none
    obj, raw = L.kl_free_bits(kl, 0.5)
    assert raw.item() == 4.0 and obj.item() == 4.0 + 2 * 0.5
    x = torch.zeros(2, 3, 4, requires_grad=True)
    L.kl_free_bits(x, 0.5)[0].backward()
    assert x.grad.abs().sum() == 0  # below the free bits nothing pushes the KL down


def test_active_units_count_channels_whose_mean_varies_over_the_batch():
    mu = torch.zeros(16, 4, 2)
    mu[:, 1] = torch.randn(16, 2)
    assert L.active_units(mu) == 1


def test_beta_schedules():
    assert L.beta(5, "constant", 10) == 1.0
    assert L.beta(5, "linear", 10) == 0.5 and L.beta(50, "linear", 10) == 1.0
    assert L.beta(12, "cyclical", 10) == 0.4 and L.beta(17, "cyclical", 10) == 1.0


def test_summed_l1_weighs_every_entry_the_same():
    pred, target = torch.zeros(2, 2, 4), torch.ones(2, 2, 4)
    w = torch.zeros(2, 2, 4)
    w[0, 0, 0] = 1.0
    assert L.summed_l1(pred, target, w) == 1.0 / 16  # masked_l1 would say 1
    w[1] = 1.0
    assert L.summed_l1(pred, target, w) == 9.0 / 16


def test_bone_length_error_and_floor():
    from humotion.motion.canonical import CANONICAL

    gt = torch.randn(2, 21, 3, 5)
    gt[:, 0] = 0.0
    valid = torch.ones(2, 21, 5)
    const = gt[..., :1].expand_as(gt).clone()  # constant bones over time
    assert L.bone_length_error(const, const, valid, CANONICAL.parents) < 1e-6
    assert L.bone_length_error(2 * const, const, valid, CANONICAL.parents) > 0.1
    assert L.floor_penetration(torch.tensor([0.1, -0.2, 0.0])).item() == torch.tensor(0.2 / 3).item()


def test_requested_label_nll_only_on_relabelled_windows():
    scores = torch.tensor([[0.9, 0.1], [0.5, 0.5]])
    req = torch.tensor([[0.0, 1.0], [1.0, 0.0]])
    assert abs(L.requested_label_nll(scores, req, torch.tensor([1.0, 0.0])).item() - math.log(10)) < 1e-5
