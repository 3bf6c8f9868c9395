"""Building blocks of the CVAE (Cai et al., ICCV 2021): sinusoidal positional embedding,
Action-Adaptive Modulation (Eq. 3), temporal residual convolutions, and the
self-attention -> cross-attention block of each decoder scale.

All tensors are channels-first sequences: ``(B, C, T)``.
"""

from __future__ import annotations

import torch
from torch import nn
import torch.nn.functional as F


def sinusoidal_embedding(length: int, dim: int, device=None) -> torch.Tensor:
    """Transformer positional embedding (Vaswani et al.).

    Returns:
        (dim, length) float32: channel 2i is sin(t / 10000^(2i/dim)), 2i+1 the cosine.
    """
    t = torch.arange(length, dtype=torch.float32, device=device)[None, :]
    i = torch.arange((dim + 1) // 2, dtype=torch.float32, device=device)[:, None]
    angle = t / torch.pow(10000.0, 2.0 * i / dim)
    pe = torch.zeros(dim, length, device=device)
    pe[0::2] = torch.sin(angle)[: (dim + 1) // 2]
    pe[1::2] = torch.cos(angle)[: dim // 2]
    return pe


class ActionAdaptiveModulation(nn.Module):
    """Eq. (3): gamma_{c,t}(PE(L)) * (h - mu_{n,c}) / sigma_{n,c} + beta_{c,t}(PE(L)).

    The action label is embedded, the sinusoidal positional embedding of each frame is added
    (so every frame gets its own code), and a temporal convolution turns the sum into the
    per-frame, per-channel scale ``gamma`` and bias ``beta`` that modulate a parameter-free
    instance normalisation. As in SPADE (Park et al.) the scale is applied as ``1 + gamma``
    so that a fresh layer starts as the identity.

    With ``num_actions == 0`` (the model without action labels, the paper's
    "ours w/o action") the AAM is removed and a plain affine instance norm is used instead.
    """

    def __init__(self, channels: int, num_actions: int, embed_dim: int = 32):
        super().__init__()
        self.num_actions = num_actions
        self.embed_dim = embed_dim
        if num_actions > 0:
            self.norm = nn.InstanceNorm1d(channels, affine=False)
            self.embed = nn.Linear(num_actions, embed_dim, bias=False)
            self.to_gamma_beta = nn.Sequential(
                nn.Conv1d(embed_dim, embed_dim, 3, padding=1),
                nn.LeakyReLU(0.2),
                nn.Conv1d(embed_dim, 2 * channels, 3, padding=1),
            )
            nn.init.zeros_(self.to_gamma_beta[-1].weight)
            nn.init.zeros_(self.to_gamma_beta[-1].bias)
        else:
            self.norm = nn.InstanceNorm1d(channels, affine=True)

    def forward(self, h: torch.Tensor, action: torch.Tensor | None) -> torch.Tensor:
        """h: (B, C, T); action: (B, A) one-hot (or soft) labels, ignored without labels."""
        x = self.norm(h)
        if self.num_actions == 0:
            return x
        T = h.shape[-1]
        code = self.embed(action)[:, :, None] + sinusoidal_embedding(T, self.embed_dim, h.device)[None]
        gamma, beta = self.to_gamma_beta(code).chunk(2, dim=1)
        return x * (1.0 + gamma) + beta


class ResConv(nn.Module):
    """Residual temporal block: conv3 -> LeakyReLU -> conv3, plus a (1x1-projected) skip."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.conv1 = nn.Conv1d(cin, cout, 3, padding=1)
        self.conv2 = nn.Conv1d(cout, cout, 3, padding=1)
        self.skip = nn.Identity() if cin == cout else nn.Conv1d(cin, cout, 1)

    def forward(self, x):
        h = self.conv2(F.leaky_relu(self.conv1(F.leaky_relu(x, 0.2)), 0.2))
        return self.skip(x) + h


class AAMResConv(nn.Module):
    """Decoder residual block whose two normalisations are Action-Adaptive Modulations."""

    def __init__(self, channels: int, num_actions: int, embed_dim: int):
        super().__init__()
        self.mod1 = ActionAdaptiveModulation(channels, num_actions, embed_dim)
        self.conv1 = nn.Conv1d(channels, channels, 3, padding=1)
        self.mod2 = ActionAdaptiveModulation(channels, num_actions, embed_dim)
        self.conv2 = nn.Conv1d(channels, channels, 3, padding=1)

    def forward(self, x, action):
        h = self.conv1(F.leaky_relu(self.mod1(x, action), 0.2))
        h = self.conv2(F.leaky_relu(self.mod2(h, action), 0.2))
        return x + h


class SelfCrossAttention(nn.Module):
    """Multi-head self-attention over the decoder frames, then cross-attention from the
    decoder frames (queries) to the encoder-A features of the same scale (keys/values).

    Both are pre-norm residual blocks; sinusoidal positions are added to queries and keys.
    """

    def __init__(self, channels: int, heads: int = 4, cross: bool = True):
        super().__init__()
        self.norm_self = nn.LayerNorm(channels)
        self.self_attn = nn.MultiheadAttention(channels, heads, batch_first=True)
        self.cross = cross
        if cross:
            self.norm_q = nn.LayerNorm(channels)
            self.norm_kv = nn.LayerNorm(channels)
            self.cross_attn = nn.MultiheadAttention(channels, heads, batch_first=True)

    def forward(self, h: torch.Tensor, enc: torch.Tensor | None) -> torch.Tensor:
        """h: (B, C, T) decoder features; enc: (B, C, T) encoder-A features. Returns (B, C, T)."""
        x = h.transpose(1, 2)  # (B, T, C)
        pe = sinusoidal_embedding(x.shape[1], x.shape[2], x.device).T[None]
        q = self.norm_self(x)
        x = x + self.self_attn(q + pe, q + pe, q, need_weights=False)[0]
        if self.cross and enc is not None:
            e = enc.transpose(1, 2)
            kv = self.norm_kv(e)
            q = self.norm_q(x)
            pe_e = sinusoidal_embedding(e.shape[1], e.shape[2], e.device).T[None]
            x = x + self.cross_attn(q + pe, kv + pe_e, kv, need_weights=False)[0]
        return x.transpose(1, 2)


def gaussian_sample(mu: torch.Tensor, logvar: torch.Tensor, generator: torch.Generator | None = None,
                    temperature: float = 1.0) -> torch.Tensor:
    """Reparameterised draw z = mu + temperature * exp(logvar / 2) * eps."""
    eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
    return mu + temperature * torch.exp(0.5 * logvar) * eps


def clamp_logvar(logvar: torch.Tensor) -> torch.Tensor:
    """Keep log-variances in a numerically safe range (std between ~0.007 and ~20)."""
    return logvar.clamp(-10.0, 6.0)


__all__ = [
    "AAMResConv",
    "ActionAdaptiveModulation",
    "ResConv",
    "SelfCrossAttention",
    "clamp_logvar",
    "gaussian_sample",
    "sinusoidal_embedding",
]
