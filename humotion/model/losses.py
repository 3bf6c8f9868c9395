"""The training objective of the unified CVAE, Eq. (2)-(11) of Cai et al. (ICCV 2021).

All functions take channels-first tensors ``(B, K, T)``; ``valid`` marks the entries the
ground truth has (the Bandai Namco sets have no hand joints) and every reconstruction term
is an average over valid entries only.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def kl_gaussians(mu_q, logvar_q, mu_p, logvar_p) -> torch.Tensor:
    """KL(q || p) of diagonal Gaussians, averaged over latent entries and the batch."""
    kl = 0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p) ** 2) / logvar_p.exp() - 1.0)
    return kl.mean()


def sigma_of_missing(missing_ratio: torch.Tensor, sigma_min: float) -> torch.Tensor:
    """sigma(m) of the smooth prior N(0, sigma^2(m) I) of Eq. (5): grows linearly from
    ``sigma_min`` (nothing missing) to 1 (everything missing). missing_ratio: (B,)."""
    return sigma_min + (1.0 - sigma_min) * missing_ratio


def kl_to_smooth_prior(mu_q, logvar_q, sigma: torch.Tensor) -> torch.Tensor:
    """Eq. (5): KL(q || N(0, sigma^2 I)), sigma (B,) per sample."""
    logvar_p = (2.0 * torch.log(sigma)).view(-1, *([1] * (mu_q.dim() - 1))).expand_as(mu_q)
    return kl_gaussians(mu_q, logvar_q, torch.zeros_like(mu_q), logvar_p)


def masked_l1(pred, target, weight) -> torch.Tensor:
    """Mean |pred - target| over the entries where ``weight`` is 1."""
    return (weight * (pred - target).abs()).sum() / weight.sum().clamp_min(1.0)


def feature_matching(fake_feats, real_feats) -> torch.Tensor:
    """Eq. (8): mean squared distance between D_B's feature maps of the reconstruction and
    of the ground truth (the latter as a fixed target), averaged over layers."""
    return sum(F.mse_loss(f, r.detach()) for f, r in zip(fake_feats, real_feats)) / len(fake_feats)


def lsgan_generator(score) -> torch.Tensor:
    """Eq. (9): [D_A(X_gen, L) - 1]^2."""
    return ((score - 1.0) ** 2).mean()


def lsgan_discriminator(real_score, fake_score) -> torch.Tensor:
    """LSGAN discriminator objective: (D(real) - 1)^2 + D(fake)^2."""
    return 0.5 * (((real_score - 1.0) ** 2).mean() + (fake_score ** 2).mean())


def classification_l1(scores_fake, scores_real) -> torch.Tensor:
    """One term of Eq. (10): || CL(X_hat) - CL(X) ||_1 of class probabilities, batch mean."""
    return (scores_fake - scores_real.detach()).abs().sum(dim=1).mean()


def generator_objective(terms: dict[str, torch.Tensor], lam: dict) -> torch.Tensor:
    """Eq. (11) with the mu trade-off of Eq. (2) on the two likelihood terms:

    L = l_KL (KL_g + KL_p) + l_ad (ad_r + ad_g) + l_m (2 mu m_r + 2 (1 - mu) m_g) + l_c c

    (mu = 0.5 gives Eq. (11) exactly).
    """
    mu = lam["mu"]
    total = lam["lambda_kl"] * (terms["kl_g"] + terms["kl_p"])
    total = total + lam["lambda_ad"] * (terms["ad_r"] + terms["ad_g"])
    total = total + lam["lambda_m"] * (2.0 * mu * terms["m_r"] + 2.0 * (1.0 - mu) * terms["m_g"])
    if "c" in terms:
        total = total + lam["lambda_c"] * terms["c"]
    return total
