"""Training windows from the data layer's clips, and the batches the trainers draw.

Clips (``humotion.motion.datasets``) are loaded on the canonical skeleton, resampled to the
model rate, and cut into windows of ``window`` frames ``stride`` apart (plus one window
aligned with the clip's end). A clip shorter than a window but at least ``min_frames`` long
is padded to a window by holding its last pose (many Bandai Namco gestures last < 2.6 s).
Windows are anchored at their first frame (:mod:`humotion.model.features`).

Shapes: ``WindowSet.features`` (N, T, J, 3) float32, ``known`` (N, T, J) bool (what the
source has), ``positions`` (N, T, J, 3) float32 world metres, ``actions`` (N,) int64.

Options of the ``data`` config (all off by default): ``merge_synonyms`` maps the labels of
:data:`SYNONYMS` onto one vocabulary; ``speeds`` also windows each training clip played
faster or slower; ``holdout_styles`` leaves the clips of those Bandai 1 styles out of the
train and test splits and makes them the ``style`` split (style-disjoint evaluation). The
batch sampler adds short prefixes, left/right mirroring (labels swapped, :func:`mirror_label`)
and bone-length scaling where the ``train`` config asks for them.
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
from humotion.motion.canonical import CANONICAL_JOINTS
from humotion.motion.masks import prediction_mask, random_task_mask
from humotion.motion.motion import Motion
from humotion.motion.preprocess import Normalizer, resample
from humotion.model.features import PELVIS, anchor, to_features

DATASETS = ("cmu", "bandai1", "bandai2")
# Labels that name one action in two datasets (CMU's folder names, Bandai's content labels).
SYNONYMS = {"walking": "walk", "running": "run"}
SHORT_PREFIX = 5  # the most frames a short prefix gives
CACHE_VERSION = 2


def canonical_action(label: str, merge: bool) -> str:
    """The label in the merged vocabulary (``merge``) or as the dataset spells it."""
    return SYNONYMS.get(label, label) if merge else label


def mirror_label(label: str, labels: list[str]) -> str:
    """The label of the left/right mirror of an action (wave-left-hand <-> wave-right-hand)
    where ``labels`` has it, else the label itself."""
    parts = label.split("-")
    swapped = "-".join({"left": "right", "right": "left"}.get(p, p) for p in parts)
    return swapped if swapped in labels else label


def _mirror_joint(name: str) -> str:
    side = {"l_": "r_", "r_": "l_"}.get(name[:2])
    return side + name[2:] if side else name


MIRROR_JOINTS = np.array([CANONICAL_JOINTS.index(_mirror_joint(n)) for n in CANONICAL_JOINTS])  # (J,)


@dataclass
class WindowSet:
    """Fixed-length windows of one split; ``datasets`` (N,) int64 indexes :data:`DATASETS`."""

    positions: np.ndarray
    known: np.ndarray
    features: np.ndarray
    feature_known: np.ndarray
    actions: np.ndarray
    clip_ids: np.ndarray
    datasets: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.actions)

    def dataset_ids(self, idx=None) -> np.ndarray:
        """(N,) or (len(idx),) int64 dataset indices (all 0 for windows saved without them)."""
        sets = self.datasets if self.datasets is not None else np.zeros(len(self), np.int64)
        return sets if idx is None else sets[idx]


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


def _in_split(clip, split: str, holdout_styles) -> bool:
    held = clip.dataset == "bandai1" and clip.style in holdout_styles
    return held if split == "style" else (clip.split == split and not held)


def _select(clips, split: str, max_per_action: int | None, holdout_styles=()):
    chosen, per_action = [], {}
    for c in clips:
        if not _in_split(c, split, holdout_styles):
            continue
        n = per_action.get(c.action, 0)
        if max_per_action is not None and n >= max_per_action:
            continue
        per_action[c.action] = n + 1
        chosen.append(c)
    return chosen


def action_labels(data_cfg: dict) -> list[str]:
    """Sorted action labels of the train split of the configured datasets (a data pack's,
    ``data.pack``, where one is named)."""
    if data_cfg.get("pack"):
        from humotion.model.datapack import Pack  # it builds on this module

        return Pack(data_cfg["pack"], data_cfg, "train").actions
    clips = mdata.index_clips(data_cfg["root"], datasets=tuple(data_cfg["datasets"]))
    merge = data_cfg.get("merge_synonyms", False)
    return sorted({canonical_action(c.action, merge) for c in clips if c.split == "train"})


def select_clips(data_cfg: dict, split: str, actions: list[str]) -> list:
    """The clips of ``split`` that the config selects, with a label among ``actions``."""
    merge = data_cfg.get("merge_synonyms", False)
    holdout = tuple(data_cfg.get("holdout_styles") or ())
    clips = mdata.index_clips(data_cfg["root"], datasets=tuple(data_cfg["datasets"]))
    clips = [c for c in _select(clips, split, data_cfg["max_clips_per_action"], holdout)
             if canonical_action(c.action, merge) in actions]
    if not clips:
        field = "data.holdout_styles" if split == "style" else "data.datasets"
        raise InputError(f"no {split} clips for the configured datasets", field=field)
    return clips


@dataclass
class Segment:
    """One clip at one speed: ``motion`` at ``fps / speed``, labelled as its dataset spells it."""

    clip: int
    action: str
    dataset: str
    speed: float
    motion: Motion


def clip_segments(clips, data_cfg: dict, speeds) -> list[Segment]:
    """Each clip (``humotion.motion.datasets`` records) loaded and resampled at each speed."""
    out = []
    for ci, clip in enumerate(clips):
        motion = mdata.load_clip(clip)
        for speed in speeds:  # played `speed` times faster: resampled at fps / speed, read at fps
            out.append(Segment(ci, clip.action, clip.dataset, float(speed), resample(motion, data_cfg["fps"] / speed)))
    return out


def _segments(data_cfg: dict, split: str, actions: list[str], speeds: tuple) -> list:
    """(clip, speed) segments of ``split``: from the data pack where one is named, else the clips."""
    if not data_cfg.get("pack"):
        return clip_segments(select_clips(data_cfg, split, actions), data_cfg, speeds)
    from humotion.model.datapack import Pack  # it builds on this module

    pack = Pack(data_cfg["pack"], data_cfg, split)
    segs = [s for s in pack.segments(data_cfg["fps"]) if s.speed in speeds]
    if {s.speed for s in segs} != set(speeds):
        raise InputError(f"{pack.path}: holds no segments at speeds {sorted(set(speeds) - {s.speed for s in segs})}",
                         field="data.pack")
    return segs


def load_windows(data_cfg: dict, split: str, actions: list[str], root: str = "position",
                 stride: int | None = None, augment: bool = False) -> WindowSet:
    """Build (or read from ``data_cfg['cache']``) the windows of ``split`` ("train", "test"
    or "style"); ``root`` is the pelvis-slot mode of :func:`humotion.model.features.to_features`;
    ``augment`` windows the clips at every speed of ``data.speeds`` (training)."""
    stride = stride or data_cfg["stride"]
    merge = data_cfg.get("merge_synonyms", False)
    holdout = tuple(data_cfg.get("holdout_styles") or ())
    speeds = tuple(data_cfg.get("speeds") or (1.0,)) if augment else (1.0,)
    extra = [CACHE_VERSION, merge, holdout, speeds] if (merge or holdout or speeds != (1.0,)) else []
    key = json.dumps([data_cfg["root"], data_cfg["datasets"], data_cfg["fps"], data_cfg["window"], stride,
                      data_cfg["min_frames"], data_cfg["max_clips_per_action"], split, actions, root, *extra])
    cache = None
    if data_cfg.get("cache"):
        cache = Path(data_cfg["cache"]) / f"windows-{hashlib.sha1(key.encode()).hexdigest()[:12]}.npz"
        if cache.exists():
            z = np.load(cache)
            return WindowSet(**{k: z[k] for k in z.files})
    pos, known, feats, fknown, acts, ids, sets = [], [], [], [], [], [], []
    for seg in _segments(data_cfg, split, actions, speeds):
        if canonical_action(seg.action, merge) not in actions:
            continue
        for p, k in clip_windows(seg.motion, seg.motion.fps, data_cfg["window"], stride, data_cfg["min_frames"]):
            f, fk = to_features(p, k, anchor(p, k), root=root)
            pos.append(p); known.append(k); feats.append(f); fknown.append(fk)
            acts.append(actions.index(canonical_action(seg.action, merge))); ids.append(seg.clip)
            sets.append(DATASETS.index(seg.dataset))
    ws = WindowSet(np.stack(pos), np.stack(known), np.stack(feats), np.stack(fknown),
                   np.array(acts, np.int64), np.array(ids, np.int64), np.array(sets, np.int64))
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        tmp = cache.with_suffix(".tmp.npz")
        np.savez(tmp, **{k: v for k, v in ws.__dict__.items() if v is not None})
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


def labels_by_dataset(ws: WindowSet, num_actions: int) -> list[np.ndarray]:
    """For each window set index d of :data:`DATASETS`, the labels with windows of that set."""
    sets = ws.dataset_ids()
    return [np.unique(ws.actions[sets == d]) for d in range(len(DATASETS))]


class BatchSampler:
    """Draws class-balanced batches with a random task mask per window.

    Each call returns x (B, K, T), valid (B, K, T), visible mask m (B, K, T) (task mask and
    valid), one-hot actions (B, A), and the window indices. Repeatable for a seed. After a
    call, ``height`` (B,) holds each window's world pelvis height at its anchor frame (metres,
    scaled with the window), for the floor term.

    Augmentation (``aug``, shares of the batch; all 0 by default): ``short_prefix`` (the task
    mask is a prediction from 0-5 frames), ``mirror`` (left/right mirrored, labels swapped;
    needs ``labels``), ``bone_scale`` (features scaled by a factor in 1 +- bone_scale).
    """

    def __init__(self, ws: WindowSet, norm: Normalizer, num_actions: int, batch_size: int, seed: int,
                 balance: float = 0.5, rank: int = 0, world: int = 1, aug: dict | None = None,
                 labels: list[str] | None = None):
        self.ws = ws
        self.norm = norm
        self.aug = {"short_prefix": 0.0, "mirror": 0.0, "bone_scale": 0.0, **(aug or {})}
        if labels is not None:
            self.mirror_action = np.array([labels.index(mirror_label(a, labels)) for a in labels])
        self.x, self.valid = to_tensor(ws.features, ws.feature_known, norm)
        t0 = np.argmax(ws.known[:, :, PELVIS], axis=1)
        self.heights = torch.from_numpy(ws.positions[np.arange(len(ws)), t0, PELVIS, 2].astype(np.float32))
        self.height = None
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

    def _task(self, T: int, J: int) -> np.ndarray:
        if self.aug["short_prefix"] > 0 and self.rng.random() < self.aug["short_prefix"]:
            return prediction_mask(T, J, int(self.rng.integers(0, SHORT_PREFIX + 1)))
        return random_task_mask(self.rng, T, J)

    def __call__(self):
        idx = self.rng.choice(len(self.ws), self.batch_size, p=self.p)
        T, J = self.ws.known.shape[1:]
        task = np.stack([self._task(T, J) for _ in idx])  # (B, T, J)
        task = torch.from_numpy(np.repeat(task, 3, axis=2).astype(np.float32)).transpose(1, 2)
        x, valid = self.x[idx], self.valid[idx]
        actions = self.ws.actions[idx]
        self.height = self.heights[idx]
        if self.aug["mirror"] > 0 or self.aug["bone_scale"] > 0:
            x, valid, actions = self._augment(x, valid, actions)
        m = task * valid
        a = torch.nn.functional.one_hot(torch.from_numpy(actions), self.num_actions).float()
        return x, valid, m, a, idx

    def _augment(self, x: torch.Tensor, valid: torch.Tensor, actions: np.ndarray):
        """Mirror / scale a batch in world units: x (B, K, T) normalised -> the same, with the
        mirrored windows' validity and labels swapped too."""
        B, K, T = x.shape
        mean = torch.from_numpy(self.norm.mean)[None, :, None]
        std = torch.from_numpy(self.norm.std)[None, :, None]
        f = (x * std + mean).view(B, K // 3, 3, T)
        v = valid.view(B, K // 3, 3, T)
        flip = torch.from_numpy(self.rng.random(B) < self.aug["mirror"])
        sign = torch.tensor([1.0, -1.0, 1.0])[None, None, :, None]
        f = torch.where(flip[:, None, None, None], f[:, MIRROR_JOINTS] * sign, f)
        v = torch.where(flip[:, None, None, None], v[:, MIRROR_JOINTS], v)
        actions = np.where(flip.numpy(), self.mirror_action[actions], actions) if flip.any() else actions
        s = self.aug["bone_scale"]
        scale = torch.from_numpy(self.rng.uniform(1.0 - s, 1.0 + s, B).astype(np.float32)) if s > 0 else torch.ones(B)
        f = f * scale[:, None, None, None]
        self.height = self.height * scale
        v = v.reshape(B, K, T)
        return ((f.reshape(B, K, T) - mean) / std) * v, v, actions
