"""Kinematic soundness of synthesized motion: bone lengths, feet against the floor, jitter.

World joint locations on the canonical skeleton, ``positions: (..., T, J, 3)`` metres z-up,
floor at z = 0; ``filled: (T, J)`` bool marks the synthesized entries a metric looks at and
``known: (T, J)`` the entries the ground truth has.
"""

from __future__ import annotations

import numpy as np

from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS

FEET = [CANONICAL_JOINTS.index(n) for n in ("l_ankle", "l_toe", "r_ankle", "r_toe")]
FLOOR_DEPTH = 0.02  # metres below the floor that count as a penetration


def bone_lengths(positions: np.ndarray) -> np.ndarray:
    """(..., T, J, 3) -> (..., T, J - 1) lengths of the bones j -> parent(j), j >= 1."""
    parents = np.asarray(CANONICAL.parents)
    return np.linalg.norm(positions[..., 1:, :] - positions[..., parents[1:], :], axis=-1)


def bone_deviation(pred: np.ndarray, gt: np.ndarray, known: np.ndarray, filled: np.ndarray) -> float:
    """Mean |length / the clip's own length - 1| over the bones of the filled frames.

    pred: (..., T, J, 3); gt: (T, J, 3) the ground truth, whose bone lengths (median over the
    frames where both ends are known) are the reference; a bone counts in a frame where an end
    is filled and both ends are known. NaN where no bone counts."""
    parents = np.asarray(CANONICAL.parents)
    both = known[:, 1:] & known[:, parents[1:]]
    use = both & (filled[:, 1:] | filled[:, parents[1:]])
    if not use.any():
        return float("nan")
    ref_len = bone_lengths(gt)
    ref = np.array([np.median(ref_len[both[:, b], b]) if both[:, b].any() else np.nan for b in range(both.shape[1])])
    dev = np.abs(bone_lengths(pred) / ref - 1.0)
    return float(dev[..., use].mean())


def floor_penetration(pred: np.ndarray, filled: np.ndarray, depth: float = FLOOR_DEPTH) -> float:
    """Share of the filled frames (a frame counts where a foot joint is filled) in which a
    foot joint lies more than ``depth`` metres below the floor. NaN with no such frame."""
    frames = filled[:, FEET].any(axis=1)
    if not frames.any():
        return float("nan")
    low = (pred[..., FEET, 2] < -depth).any(axis=-1)  # (..., T)
    return float(low[..., frames].mean())


def acceleration_mm(pred: np.ndarray, filled: np.ndarray) -> float:
    """Mean norm of the second difference (mm / frame^2) at the filled entries that have a
    frame on each side. NaN where there is none."""
    acc = np.linalg.norm(pred[..., 2:, :, :] - 2.0 * pred[..., 1:-1, :, :] + pred[..., :-2, :, :], axis=-1)
    use = filled[1:-1]
    if not use.any():
        return float("nan")
    return float(1000.0 * acc[..., use].mean())
