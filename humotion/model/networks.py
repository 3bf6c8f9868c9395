"""The networks of the unified CVAE (Cai et al., ICCV 2021, Fig. 2 and 4).

- :class:`MotionEncoder` -- encoder A (visible regions ``M * X`` and the mask ``M`` ->
  conditional prior p(z | X_i)) and encoder B (ground truth of the missing regions
  ``(1 - M) * X`` and ``1 - M`` -> posterior q(z | X_u)) share this architecture, not weights.
- :class:`MotionDecoder` -- shared by both paths: multi-scale 1-D temporal convolution blocks
  with Action-Adaptive Modulation, and at each scale self-attention then cross-attention to
  the encoder-A features of that scale.
- :class:`MotionCVAE` -- the two encoders and the decoder; training forward and sampling.
- :class:`MotionDiscriminator` -- action-conditioned temporal conv discriminator (D_A, D_B).
- :class:`SkeletonClassifier` -- ST-GCN style classifier over the canonical skeleton graph.

Sequences are channels-first: ``x: (B, K, T)`` with K = 3 * J normalised features (see
:mod:`humotion.model.features`), masks ``m: (B, K, T)`` float {0, 1}, actions ``(B, A)`` one-hot.
The all-zero action code is the "no label" code (the AAM's embedding has no bias), which a
model trained with label dropout knows; classifier-free guidance mixes the two decodings.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
import torch.nn.functional as F

from humotion.model.layers import AAMResConv, ResConv, SelfCrossAttention, clamp_logvar, gaussian_sample


class MotionEncoder(nn.Module):
    """Temporal conv pyramid: (B, 2K, T) -> features at T, T/2, ..., T/2^levels and a
    diagonal Gaussian over a latent sequence z: (B, Z, T/2^levels)."""

    def __init__(self, in_channels: int, channels: int, latent_channels: int, levels: int):
        super().__init__()
        self.stem = nn.Conv1d(in_channels, channels, 3, padding=1)
        self.blocks = nn.ModuleList([ResConv(channels, channels)])
        self.downs = nn.ModuleList()
        for _ in range(levels):
            self.downs.append(nn.Conv1d(channels, channels, 4, stride=2, padding=1))
            self.blocks.append(ResConv(channels, channels))
        self.to_latent = nn.Conv1d(channels, 2 * latent_channels, 3, padding=1)

    def forward(self, x: torch.Tensor):
        """Returns (features list finest-first, mu, logvar)."""
        h = self.blocks[0](self.stem(x))
        feats = [h]
        for down, block in zip(self.downs, self.blocks[1:]):
            h = block(F.leaky_relu(down(h), 0.2))
            feats.append(h)
        mu, logvar = self.to_latent(F.leaky_relu(h, 0.2)).chunk(2, dim=1)
        return feats, mu, clamp_logvar(logvar)


class MotionDecoder(nn.Module):
    """z (B, Z, T/2^levels) + encoder-A features -> X_hat (B, K, T)."""

    def __init__(self, out_channels: int, channels: int, latent_channels: int, levels: int,
                 num_actions: int, embed_dim: int, heads: int, cross_attention: bool,
                 concat_condition: bool = True):
        super().__init__()
        self.concat_condition = concat_condition
        self.inp = nn.Conv1d(latent_channels + (channels if concat_condition else 0), channels, 3, padding=1)
        self.blocks = nn.ModuleList([AAMResConv(channels, num_actions, embed_dim) for _ in range(levels + 1)])
        self.attn = nn.ModuleList([SelfCrossAttention(channels, heads, cross_attention) for _ in range(levels + 1)])
        self.ups = nn.ModuleList([nn.Conv1d(channels, channels, 3, padding=1) for _ in range(levels)])
        self.out = nn.Conv1d(channels, out_channels, 3, padding=1)

    def forward(self, z: torch.Tensor, enc_feats: list[torch.Tensor], action: torch.Tensor | None) -> torch.Tensor:
        coarse_first = enc_feats[::-1]
        h = self.inp(torch.cat([z, coarse_first[0]], dim=1) if self.concat_condition else z)
        for level, (block, attn) in enumerate(zip(self.blocks, self.attn)):
            h = block(h, action)
            h = attn(h, coarse_first[level])
            if level < len(self.ups):
                h = self.ups[level](F.interpolate(h, scale_factor=2, mode="nearest"))
        return self.out(F.leaky_relu(h, 0.2))


class MotionCVAE(nn.Module):
    """Encoder A, encoder B and the shared decoder.

    Args:
        features: K, channels per frame (3 * 21 for the canonical skeleton).
        channels: width of every temporal conv / attention layer.
        latent_channels: Z, channels of the latent sequence.
        levels: number of 2x temporal down-samplings (T must be divisible by 2**levels).
        num_actions: A; 0 builds the model without action labels (no AAM).
        concat_condition: the decoder's input is z beside the coarsest encoder-A features
            (False: z alone, the visible frames reach the decoder by cross-attention only, so
            it must use z for what they do not say).
        residual: the decoder output is a correction added to the per-channel linear
            interpolation of the given entries (:func:`interpolate_given`), initialised to 0.
        hold_channels: with ``residual``, the first this many channels (the root velocity,
            3) are bridged across a gap by the constant mean of its two edge values instead
            of a ramp: a constant velocity integrates to the straight pelvis path, so a fresh
            model is the world-space linear interpolation (a ramp of the edge frames'
            velocities bends the path, and those two frames' speeds are not the gap's).
    """

    def __init__(self, features: int = 63, channels: int = 64, latent_channels: int = 16, levels: int = 3,
                 num_actions: int = 0, embed_dim: int = 32, heads: int = 4, cross_attention: bool = True,
                 concat_condition: bool = True, residual: bool = False, hold_channels: int = 0):
        super().__init__()
        self.features = features
        self.hold_channels = hold_channels
        self.levels = levels
        self.num_actions = num_actions
        self.residual = residual
        self.encoder_a = MotionEncoder(2 * features, channels, latent_channels, levels)
        self.encoder_b = MotionEncoder(2 * features, channels, latent_channels, levels)
        self.decoder = MotionDecoder(features, channels, latent_channels, levels, num_actions, embed_dim, heads,
                                     cross_attention, concat_condition)
        if residual:
            nn.init.zeros_(self.decoder.out.weight)
            nn.init.zeros_(self.decoder.out.bias)

    def decode(self, z: torch.Tensor, feats: list[torch.Tensor], x: torch.Tensor, m: torch.Tensor,
               action: torch.Tensor | None, guidance: float = 1.0) -> torch.Tensor:
        """X_hat (B, K, T) from z, encoder-A features and the given entries ``x * m``.

        ``guidance`` w is classifier-free guidance: D(z, null) + w (D(z, a) - D(z, null)),
        the null code all zeros; w = 1 is the plain conditional decoder (one pass)."""
        if action is not None and guidance != 1.0:
            both = self.decoder(torch.cat([z, z]), [torch.cat([f, f]) for f in feats],
                                torch.cat([action, torch.zeros_like(action)]))
            cond, null = both.chunk(2)
            out = null + guidance * (cond - null)
        else:
            out = self.decoder(z, feats, action)
        return out + interpolate_given(x, m, self.hold_channels) if self.residual else out

    def prior(self, x: torch.Tensor, m: torch.Tensor):
        """p(z | X_i) from the visible regions: returns (encoder-A features, mu_p, logvar_p)."""
        return self.encoder_a(torch.cat([x * m, m], dim=1))

    def posterior(self, x: torch.Tensor, missing: torch.Tensor):
        """q(z | X_u) from the ground truth of the missing regions: (mu_q, logvar_q)."""
        _, mu, logvar = self.encoder_b(torch.cat([x * missing, missing], dim=1))
        return mu, logvar

    def forward(self, x: torch.Tensor, m: torch.Tensor, valid: torch.Tensor, action: torch.Tensor | None,
                gen_action: torch.Tensor | None = None):
        """Both training paths.

        Args:
            x: (B, K, T) ground truth (invalid entries 0); m: (B, K, T) visible mask (subset of
            ``valid``); valid: (B, K, T) entries the ground truth has; action: (B, A) or None;
            gen_action: (B, A) the label the generative path is asked for (default ``action``).
        Returns:
            dict with ``gen`` and ``rec`` (B, K, T) raw decoder outputs of the generative
            (z ~ p) and reconstructive (z ~ q) paths, and mu/logvar of p and q.
        """
        feats, mu_p, logvar_p = self.prior(x, m)
        mu_q, logvar_q = self.posterior(x, (1.0 - m) * valid)
        z_p = gaussian_sample(mu_p, logvar_p)
        z_q = gaussian_sample(mu_q, logvar_q)
        gen = self.decode(z_p, feats, x, m, action if gen_action is None else gen_action)
        rec = self.decode(z_q, feats, x, m, action)
        return {"gen": gen, "rec": rec, "mu_p": mu_p, "logvar_p": logvar_p, "mu_q": mu_q, "logvar_q": logvar_q}

    @torch.no_grad()
    def generate(self, x: torch.Tensor, m: torch.Tensor, action: torch.Tensor | None,
                 generator: torch.Generator | None = None, raw: bool = False,
                 temperature: float = 1.0, guidance: float = 1.0) -> torch.Tensor:
        """Test path: z ~ p(z | X_i), decode, keep the given values: M*X + (1-M)*X_hat.

        x, m: (B, K, T); action: (B, A) or None. Returns (B, K, T); with ``raw`` the decoder
        output X_hat itself (for callers that paste the given values back themselves).
        ``temperature`` scales the prior's standard deviation (more varied draws above 1);
        ``guidance`` is the classifier-free guidance scale (see :meth:`decode`).
        """
        feats, mu_p, logvar_p = self.prior(x, m)
        z = gaussian_sample(mu_p, logvar_p, generator, temperature)
        x_hat = self.decode(z, feats, x, m, action, guidance)
        return x_hat if raw else torch.where(m > 0.5, x, x_hat)


def interpolate_given(x: torch.Tensor, m: torch.Tensor, hold_channels: int = 0) -> torch.Tensor:
    """Per-channel linear interpolation along time through the given entries.

    x, m: (B, K, T), m {0, 1}. Returns (B, K, T): the given values where m is 1, between two
    given frames the straight line through them, before the first / after the last the
    nearest given value held, 0 for a channel never given. The first ``hold_channels``
    channels (root velocities) are bridged by the constant mean of the two given values
    instead of the straight line between them.
    """
    T = x.shape[-1]
    t = torch.arange(T, device=x.device).expand_as(x)
    given = m > 0.5
    prev = torch.where(given, t, torch.full_like(t, -1)).cummax(dim=2).values
    nxt = torch.where(given, t, torch.full_like(t, T)).flip(2).cummin(dim=2).values.flip(2)
    has_prev, has_next = prev >= 0, nxt < T
    vp = x.gather(2, prev.clamp(0, T - 1))
    vn = x.gather(2, nxt.clamp(0, T - 1))
    w = ((t - prev) / (nxt - prev).clamp_min(1)).to(x.dtype)
    inside = vp + w * (vn - vp)
    if hold_channels:
        hold = torch.zeros_like(given)
        hold[:, :hold_channels] = True
        inside = torch.where(hold & ~given, 0.5 * (vp + vn), inside)
    return torch.where(has_prev & has_next, inside, torch.where(has_prev, vp, torch.where(has_next, vn, torch.zeros_like(x))))


class MotionDiscriminator(nn.Module):
    """Action-conditioned temporal conv discriminator.

    Input (B, K, T) and one-hot labels (B, A) broadcast over time as extra channels (none
    without labels). Returns (patch scores (B, 1, T/8), list of intermediate feature maps),
    the latter used by D_B's mean feature matching loss (Eq. 8).
    """

    def __init__(self, features: int = 63, channels: int = 64, num_actions: int = 0):
        super().__init__()
        self.num_actions = num_actions
        c = channels
        self.layers = nn.ModuleList([
            nn.Conv1d(features + num_actions, c, 3, padding=1),
            nn.Conv1d(c, c, 4, stride=2, padding=1),
            nn.Conv1d(c, 2 * c, 4, stride=2, padding=1),
            nn.Conv1d(2 * c, 2 * c, 4, stride=2, padding=1),
        ])
        self.head = nn.Conv1d(2 * c, 1, 3, padding=1)

    def forward(self, x: torch.Tensor, action: torch.Tensor | None):
        if self.num_actions > 0:
            x = torch.cat([x, action[:, :, None].expand(-1, -1, x.shape[-1])], dim=1)
        feats = []
        h = x
        for layer in self.layers:
            h = F.leaky_relu(layer(h), 0.2)
            feats.append(h)
        return self.head(h), feats


def skeleton_partitions(parents: np.ndarray) -> np.ndarray:
    """ST-GCN spatial-configuration partitions of a kinematic tree.

    Returns:
        (3, J, J) float32 normalised adjacencies: self links, links towards the root
        (centripetal), links away from the root (centrifugal).
    """
    J = len(parents)
    A = np.zeros((3, J, J), np.float32)
    A[0] = np.eye(J)
    for j, p in enumerate(parents):
        if p >= 0:
            A[1, j, p] = 1.0  # j gathers from its parent (towards the root)
            A[2, p, j] = 1.0  # the parent gathers from its child
    deg = A.sum(axis=(0, 2))  # in-degree over all partitions
    return A / deg[None, :, None]


class _STGCNBlock(nn.Module):
    def __init__(self, cin: int, cout: int, A: torch.Tensor, stride: int):
        super().__init__()
        self.register_buffer("A", A)
        self.importance = nn.Parameter(torch.ones_like(A))
        self.gcn = nn.Conv2d(cin, cout * A.shape[0], 1)
        self.tcn = nn.Sequential(
            nn.BatchNorm2d(cout), nn.ReLU(),
            nn.Conv2d(cout, cout, (9, 1), stride=(stride, 1), padding=(4, 0)),
            nn.BatchNorm2d(cout),
        )
        self.res = (
            nn.Identity() if cin == cout and stride == 1
            else nn.Sequential(nn.Conv2d(cin, cout, 1, stride=(stride, 1)), nn.BatchNorm2d(cout))
        )

    def forward(self, x):
        B, _, T, J = x.shape
        y = self.gcn(x).view(B, self.A.shape[0], -1, T, J)
        y = torch.einsum("bkctv,kwv->bctw", y, self.A * self.importance)
        return F.relu(self.tcn(y) + self.res(x))


class SkeletonClassifier(nn.Module):
    """ST-GCN style action classifier (Yan et al., AAAI 2018) on the canonical skeleton.

    Input: (B, K, T) normalised features with K = 3 * J (joint-major: joint j holds channels
    3j..3j+2). ``forward`` returns logits (B, A); ``features`` the pooled last-layer feature
    (B, C) used for FID and Diversity.
    """

    def __init__(self, parents: np.ndarray, num_actions: int, channels: int = 32):
        super().__init__()
        A = torch.from_numpy(skeleton_partitions(np.asarray(parents)))
        self.num_joints = A.shape[-1]
        self.data_bn = nn.BatchNorm1d(3 * self.num_joints)
        c = channels
        self.blocks = nn.ModuleList([
            _STGCNBlock(3, c, A, 2),
            _STGCNBlock(c, 2 * c, A, 2),
            _STGCNBlock(2 * c, 2 * c, A, 2),
        ])
        self.fc = nn.Linear(2 * c, num_actions)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        B, K, T = x.shape
        h = self.data_bn(x).view(B, self.num_joints, 3, T).permute(0, 2, 3, 1)  # (B, 3, T, J)
        for block in self.blocks:
            h = block(h)
        return h.mean(dim=(2, 3))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.features(x))


def cvae_from_config(model_cfg: dict, num_actions: int, features: int = 63) -> MotionCVAE:
    """The CVAE a validated ``model`` config section describes (no labels when
    ``actions`` is false)."""
    return MotionCVAE(
        features=features,
        channels=model_cfg["channels"],
        latent_channels=model_cfg["latent_channels"],
        levels=model_cfg["levels"],
        num_actions=num_actions if model_cfg["actions"] else 0,
        embed_dim=model_cfg["embed_dim"],
        heads=model_cfg["heads"],
        cross_attention=model_cfg["cross_attention"],
        concat_condition=model_cfg.get("concat_condition", True),
        residual=model_cfg.get("residual", False),
        hold_channels=3 if (model_cfg.get("residual_root", "linear") == "constant" and model_cfg["root_trajectory"]
                            and model_cfg.get("root_representation", "position") == "velocity") else 0,
    )


def classifier_from_config(model_cfg: dict, num_actions: int) -> SkeletonClassifier:
    from humotion.motion.canonical import CANONICAL

    return SkeletonClassifier(CANONICAL.parents, num_actions, channels=model_cfg["classifier_channels"])
