"""Training windows from the data layer's clips, and the batches the trainers draw.

Clips (``humotion.motion.datasets``) are loaded on the canonical skeleton, resampled to the
model rate, and cut into windows of ``window`` frames ``stride`` apart (plus one window
aligned with the clip's end). A clip shorter than a window but at least ``min_frames`` long
is padded to a window by holding its last pose (many Bandai Namco gestures last < 2.6 s).
Windows are anchored at their first frame (:mod:`humotion.model.features`).

Shapes: ``WindowSet.features`` (N, T, J, 3) float32, ``known`` (N, T, J) bool (what the
source has), ``positions`` (N, T, J, 3) float32 world metres, ``actions`` (N,) int64.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from humotion.errors import InputError
from humotion.motion import datasets as mdata
from humotion.motion.masks import random_task_mask
from humotion.motion.motion import Motion
from humotion.motion.preprocess import Normalizer, resample
from humotion.model.features import anchor, to_features


@dataclass
class WindowSet:
    """Fixed-length windows of one split."""

    positions: np.ndarray
    known: np.ndarray
    features: np.ndarray
    feature_known: np.ndarray
    actions: np.ndarray
    clip_ids: np.ndarray

    def __len__(self) -> int:
        return len(self.actions)


def clip_windows(motion: Motion, fps: float, length: int, stride: int, min_frames: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(positions (T,J,3), mask (T,J)) windows of one clip at ``fps``."""
    m = resample(motion, fps)
    T = m.num_frames
    if T < min_frames:
        return []
    if T < length:
        pad = length - T
        pos = np.concatenate([m.positions, np.repeat(m.positions[-1:], pad, 0)])
        mask = np.concatenate([m.mask, np.repeat(m.mask[-1:], pad, 0)])
        return [(pos, mask)]
    starts = list(range(0, T - length + 1, stride))
    if starts[-1] != T - length:
        starts.append(T - length)
    return [(m.positions[s:s + length], m.mask[s:s + length]) for s in starts]


def _select(clips, split: str, max_per_action: int | None):
    chosen, per_action = [], {}
    for c in clips:
        if c.split != split:
            continue
        n = per_action.get(c.action, 0)
        if max_per_action is not None and n >= max_per_action:
            continue
        per_action[c.action] = n + 1
        chosen.append(c)
    return chosen


def action_labels(data_cfg: dict) -> list[str]:
    """Sorted action labels of the train split of the configured datasets."""
    clips = mdata.index_clips(data_cfg["root"], datasets=tuple(data_cfg["datasets"]))
    return sorted({c.action for c in clips if c.split == "train"})


def load_windows(data_cfg: dict, split: str, actions: list[str], root: str = "position",
                 stride: int | None = None) -> WindowSet:
    """Build (or read from ``data_cfg['cache']``) the windows of ``split``; ``root`` is the
    pelvis-slot mode of :func:`humotion.model.features.to_features`."""
    stride = stride or data_cfg["stride"]
    key = json.dumps([data_cfg["root"], data_cfg["datasets"], data_cfg["fps"], data_cfg["window"], stride,
                      data_cfg["min_frames"], data_cfg["max_clips_per_action"], split, actions, root])
    cache = None
    if data_cfg.get("cache"):
        cache = Path(data_cfg["cache"]) / f"windows-{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"
        if cache.exists():
            z = np.load(cache)
            return WindowSet(**{k: z[k] for k in z.files})
    clips = mdata.index_clips(data_cfg["root"], datasets=tuple(data_cfg["datasets"]))
    clips = [c for c in _select(clips, split, data_cfg["max_clips_per_action"]) if c.action in actions]
    if not clips:
        raise InputError(f"no {split} clips for the configured datasets", field="data.datasets")
    pos, known, feats, fknown, acts, ids = [], [], [], [], [], []
    for ci, clip in enumerate(clips):
        motion = mdata.load_clip(clip)
        for p, k in clip_windows(motion, data_cfg["fps"], data_cfg["window"], stride, data_cfg["min_frames"]):
            f, fk = to_features(p, k, anchor(p, k), root=root)
            pos.append(p); known.append(k); feats.append(f); fknown.append(fk)
            acts.append(actions.index(clip.action)); ids.append(ci)
    ws = WindowSet(np.stack(pos), np.stack(known), np.stack(feats), np.stack(fknown),
                   np.array(acts, np.int64), np.array(ids, np.int64))
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_suffix(".tmp.npz")
        np.savez(tmp, **ws.__dict__)
        tmp.replace(cache)
    return ws


def fit_normalizer(ws: WindowSet) -> Normalizer:
    """Per-feature mean/std over the known entries, features flattened to K = 3 J."""
    N, T, J, _ = ws.features.shape
    x = ws.features.reshape(N * T, J * 3)
    m = np.repeat(ws.feature_known.reshape(N * T, J), 3, axis=1)
    return Normalizer.fit(x, m)


def to_tensor(features: np.ndarray, known: np.ndarray, norm: Normalizer):
    """(N, T, J, 3) features + (N, T, J) known -> normalised x (N, K, T) and mask (N, K, T),
    unknown entries 0."""
    N, T, J, _ = features.shape
    x = norm.normalize(features.reshape(N, T, J * 3)).astype(np.float32)
    m = np.repeat(known, 3, axis=2).astype(np.float32)
    x = x * m
    return torch.from_numpy(x).transpose(1, 2).contiguous(), torch.from_numpy(m).transpose(1, 2).contiguous()


def from_tensor(x: torch.Tensor, norm: Normalizer) -> np.ndarray:
    """Normalised (N, K, T) -> features (N, T, J, 3)."""
    a = x.detach().transpose(1, 2).cpu().numpy()
    N, T, K = a.shape
    return norm.denormalize(a).reshape(N, T, K // 3, 3).astype(np.float32)


class BatchSampler:
    """Draws class-balanced batches with a random task mask per window.

    Each call returns x (B, K, T), valid (B, K, T), visible mask m (B, K, T) (task mask and
    valid), one-hot actions (B, A), and the window indices. Repeatable for a seed.
    """

    def __init__(self, ws: WindowSet, norm: Normalizer, num_actions: int, batch_size: int, seed: int,
                 balance: float = 0.5, rank: int = 0, world: int = 1):
        self.ws = ws
        self.x, self.valid = to_tensor(ws.features, ws.feature_known, norm)
        counts = np.bincount(ws.actions, minlength=num_actions).astype(np.float64)
        w = counts[ws.actions] ** -balance
        self.p = w / w.sum()
        self.num_actions = num_actions
        self.batch_size = batch_size
        self.rng = np.random.default_rng([seed, rank, world])

    def state(self) -> dict:
        return self.rng.bit_generator.state

    def set_state(self, state: dict) -> None:
        self.rng.bit_generator.state = state

    def __call__(self):
        idx = self.rng.choice(len(self.ws), self.batch_size, p=self.p)
        T, J = self.ws.known.shape[1:]
        task = np.stack([random_task_mask(self.rng, T, J) for _ in idx])  # (B, T, J)
        task = torch.from_numpy(np.repeat(task, 3, axis=2).astype(np.float32)).transpose(1, 2)
        x, valid = self.x[idx], self.valid[idx]
        m = task * valid
        a = torch.nn.functional.one_hot(torch.from_numpy(self.ws.actions[idx]), self.num_actions).float()
        return x, valid, m, a, idx
