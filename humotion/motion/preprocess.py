"""Preprocessing for learning: resampling, fixed-length windows, normalisation statistics."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from humotion.errors import InputError
from humotion.fileio import write_json
from humotion.motion.motion import Motion

DEFAULT_FPS = 25.0
DEFAULT_WINDOW = 64


def resample(motion: Motion, fps: float = DEFAULT_FPS) -> Motion:
    """Linear interpolation of joint locations to ``fps``.

    A resampled frame is valid (mask True) only where both source frames it blends are.
    Returns a Motion with T' = floor((T - 1) * fps / motion.fps) + 1 frames.
    """
    if fps <= 0:
        raise InputError(f"fps must be positive, got {fps}", field="fps")
    if abs(fps - motion.fps) < 1e-9:
        return motion
    T = motion.num_frames
    n = int(np.floor((T - 1) * fps / motion.fps + 1e-9)) + 1
    t = np.arange(n) * (motion.fps / fps)
    i0 = np.minimum(np.floor(t).astype(int), T - 1)
    i1 = np.minimum(i0 + 1, T - 1)
    w = (t - i0).astype(np.float32)[:, None, None]
    pos = (1 - w) * motion.positions[i0] + w * motion.positions[i1]
    mask = motion.mask[i0] & (motion.mask[i1] | (w[:, :, 0] == 0))
    pos[~mask] = 0.0
    return replace(motion, positions=pos.astype(np.float32), mask=mask, fps=float(fps))


def windows(motion: Motion, length: int = DEFAULT_WINDOW, stride: int | None = None) -> list[Motion]:
    """Cut fixed-length windows, ``stride`` frames apart (default: half a window).

    A clip shorter than ``length`` gives no window.
    """
    if length < 1:
        raise InputError("window length must be at least 1", field="length")
    stride = stride or max(1, length // 2)
    return [motion.slice(s, s + length) for s in range(0, motion.num_frames - length + 1, stride)]


@dataclass
class Normalizer:
    """Per-feature mean and standard deviation.

    Attributes:
        mean: (F,) float32.
        std: (F,) float32, floored at ``eps`` so constant features do not blow up.
    """

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, x: np.ndarray, mask: np.ndarray | None = None, eps: float = 1e-3) -> "Normalizer":
        """Fit on x (N, T, F) (or any (..., F)); where ``mask`` (same shape) is False the
        value is ignored."""
        x = np.asarray(x, np.float64).reshape(-1, np.shape(x)[-1])
        if mask is None:
            mean, std = x.mean(0), x.std(0)
        else:
            m = np.asarray(mask, bool).reshape(-1, x.shape[-1])
            cnt = np.maximum(m.sum(0), 1)
            mean = (x * m).sum(0) / cnt
            std = np.sqrt((((x - mean) * m) ** 2).sum(0) / cnt)
        return cls(mean.astype(np.float32), np.maximum(std, eps).astype(np.float32))

    def normalize(self, x):
        return (x - self.mean) / self.std

    def denormalize(self, x):
        return x * self.std + self.mean

    def save(self, path) -> Path:
        """JSON beside the data it describes."""
        return write_json(path, {"mean": self.mean.tolist(), "std": self.std.tolist()})

    @classmethod
    def load(cls, path) -> "Normalizer":
        path = Path(path)
        try:
            d = json.loads(path.read_text())
            return cls(np.array(d["mean"], np.float32), np.array(d["std"], np.float32))
        except (OSError, ValueError, KeyError) as e:
            raise InputError(f"not a normaliser file ({e})", path=path) from None
