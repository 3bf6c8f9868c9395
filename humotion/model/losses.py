"""The training objective of the unified CVAE, Eq. (2)-(11) of Cai et al. (ICCV 2021).

All functions take channels-first tensors ``(B, K, T)``; ``valid`` marks the entries the
ground truth has (the Bandai Namco sets have no hand joints) and every reconstruction term
is an average over valid entries only.

Two reductions (``loss.reduction``): ``entry`` averages every term per entry (per latent
element for the KL), as the bundled checkpoint was trained; ``sample`` sums each term over a
sample's entries (a per-sample ELBO, both divided by the same K * T so the paper's lambdas
keep their scale), with free bits per latent channel and a beta schedule on the KL terms.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def kl_elements(mu_q, logvar_q, mu_p, logvar_p) -> torch.Tensor:
    """Element-wise KL(q || p) of diagonal Gaussians, shape of ``mu_q``."""
    return 0.5 * (logvar_p - logvar_q + (logvar_q.exp() + (mu_q - mu_p) ** 2) / logvar_p.exp() - 1.0)


def kl_gaussians(mu_q, logvar_q, mu_p, logvar_p) -> torch.Tensor:
    """KL(q || p) of diagonal Gaussians, averaged over latent entries and the batch."""
    return kl_elements(mu_q, logvar_q, mu_p, logvar_p).mean()


def kl_free_bits(kl: torch.Tensor, free_bits: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample summed KL with free bits per latent channel (Kingma et al. 2016).

    kl: (B, Z, T') element-wise KL. Each channel's KL is summed over the latent frames and
    averaged over the batch; a channel below ``free_bits`` nats costs ``free_bits`` (no
    gradient pushes it further towards the prior). Returns (objective, raw), both in nats
    per sample: the clamped sum over channels and the plain sum.
    """
    per_channel = kl.sum(dim=2).mean(dim=0)  # (Z,)
    return per_channel.clamp_min(free_bits).sum(), per_channel.sum()


def active_units(mu: torch.Tensor, threshold: float = 0.01) -> int:
    """Latent channels whose posterior mean varies over the batch (Burda et al. 2016):
    mu (B, Z, T') -> the number of channels with Var_batch(mu) > ``threshold`` (averaged
    over the latent frames)."""
    if mu.shape[0] < 2:
        return 0
    return int((mu.detach().float().var(dim=0).mean(dim=1) > threshold).sum().item())


def beta(step: int, schedule: str, steps: int) -> float:
    """KL weight at ``step``: 1 (constant); 0 -> 1 linearly over ``steps`` (linear); or
    cyclical (Fu et al. 2019): each period of ``steps`` rises over its first half, then stays 1."""
    if schedule == "constant":
        return 1.0
    if schedule == "linear":
        return min(1.0, step / steps)
    return min(1.0, 2.0 * (step % steps) / steps)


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


def summed_l1(pred, target, weight) -> torch.Tensor:
    """Per-sample sum of ``weight * |pred - target|`` over (K, T), divided by K * T and
    averaged over the batch: every synthesized entry weighs the same, however many there are."""
    return (weight * (pred - target).abs()).sum() / pred.numel()


def bone_lengths(rel: torch.Tensor, parents) -> torch.Tensor:
    """Bone lengths of root-relative joint locations rel (B, J, 3, T) (joint 0 the pelvis,
    at the origin): (B, J - 1, T) metres, bone j -> parent(j) for j >= 1."""
    rel = torch.cat([torch.zeros_like(rel[:, :1]), rel[:, 1:]], dim=1)
    idx = torch.as_tensor(list(parents[1:]), device=rel.device)
    return (rel[:, 1:] - rel[:, idx]).norm(dim=2)


def bone_length_error(pred_rel, gt_rel, valid, parents) -> torch.Tensor:
    """Mean |length - the window's own length| (metres) over the bones and frames both ends
    of which are valid. pred_rel, gt_rel: (B, J, 3, T); valid: (B, J, T) {0, 1}."""
    idx = torch.as_tensor(list(parents[1:]), device=valid.device)
    w = valid[:, 1:] * valid[:, idx]  # (B, J - 1, T)
    target = (bone_lengths(gt_rel, parents) * w).sum(dim=2) / w.sum(dim=2).clamp_min(1.0)  # (B, J - 1)
    err = (bone_lengths(pred_rel, parents) - target.detach()[..., None]).abs()
    return (err * w).sum() / w.sum().clamp_min(1.0)


def floor_penetration(z: torch.Tensor) -> torch.Tensor:
    """Mean depth (metres) below the floor z = 0 of foot heights z (any shape)."""
    return F.relu(-z).mean()


def requested_label_nll(scores, requested, weight) -> torch.Tensor:
    """-log CL(X_hat)[requested] for the windows where ``weight`` (B,) is 1 (relabelled ones):
    the classifier must find the label the generator was asked for. scores: (B, A)
    probabilities; requested: (B, A) one-hot."""
    nll = -torch.log((scores * requested).sum(dim=1).clamp_min(1e-6))
    return (nll * weight).sum() / weight.sum().clamp_min(1.0)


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


def classification_l1(scores_fake, scores_real, weight=None) -> torch.Tensor:
    """One term of Eq. (10): || CL(X_hat) - CL(X) ||_1 of class probabilities, batch mean
    (over the windows where ``weight`` (B,) is 1, when given)."""
    per = (scores_fake - scores_real.detach()).abs().sum(dim=1)
    return per.mean() if weight is None else (per * weight).sum() / weight.sum().clamp_min(1.0)


def generator_objective(terms: dict[str, torch.Tensor], lam: dict, kl_weight: float = 1.0) -> torch.Tensor:
    """Eq. (11) with the mu trade-off of Eq. (2) on the two likelihood terms:

    L = b l_KL (KL_g + KL_p) + l_ad (ad_r + ad_g) + l_m (2 mu m_r + 2 (1 - mu) m_g) + l_c c
        [+ l_relabel relabel + l_bone bone + l_floor floor + l_prior prior]

    (mu = 0.5, b = 1 gives Eq. (11) exactly); ``kl_weight`` is b, the beta schedule's value.
    The KL terms are ``kl_g_obj`` / ``kl_p_obj`` (free bits applied) where present; ``prior``
    is KL(stop-grad q || p), which fits the prior to the posterior whatever b is; ``relabel``
    (the relabelled windows' -log CL[requested]) weighs ``lambda_relabel``, else ``lambda_c``.
    """
    mu = lam["mu"]
    kl = terms.get("kl_g_obj", terms["kl_g"]) + terms.get("kl_p_obj", terms["kl_p"])
    total = kl_weight * lam["lambda_kl"] * kl
    total = total + lam["lambda_ad"] * (terms["ad_r"] + terms["ad_g"])
    total = total + lam["lambda_m"] * (2.0 * mu * terms["m_r"] + 2.0 * (1.0 - mu) * terms["m_g"])
    if "c" in terms:
        total = total + lam["lambda_c"] * terms["c"]
    if "relabel" in terms:  # the relabelled windows' -log CL[requested], lambda_c unless lambda_relabel is set
        w = lam.get("lambda_relabel")
        total = total + (lam["lambda_c"] if w is None else w) * terms["relabel"]
    for key in ("bone", "floor", "prior"):
        if key in terms:
            total = total + lam.get(f"lambda_{key}", 0.0) * terms[key]
    return total
