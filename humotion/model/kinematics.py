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


# Each leg's knee -> (hip, ankle): the ankle stays where it is drawn (on the floor, where the feet
# are) and the knee moves to make both bones whole. Laid along their drawn directions instead,
# legs drawn short pushed the feet through the floor (held-out styles: 0.51 -> 1.84 % of filled
# frames more than 2 cm under it); arms bent the same way moved the elbows, and the motion
# lost more than it gained (best-of-50 39.5 -> 40.4 mm, accel. 8.6 -> 9.5 mm/frame^2).
LIMBS = {CANONICAL_JOINTS.index(m): (CANONICAL_JOINTS.index(r), CANONICAL_JOINTS.index(e))
         for r, m, e in (("l_hip", "l_knee", "l_ankle"), ("r_hip", "r_knee", "r_ankle"))}


def _along(parent: np.ndarray, v: np.ndarray, length: float) -> np.ndarray:
    """parent + v at ``length`` (v as it is where it is shorter than 1 micrometre or length is unknown)."""
    if not (np.isfinite(length) and length > 0):
        return parent + v
    n = np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]
    return parent + v * np.where(n > 1e-6, length / np.maximum(n, 1e-6), 1.0)


def _two_bone(a: np.ndarray, b0: np.ndarray, c: np.ndarray, l1: float, l2: float) -> tuple[np.ndarray, np.ndarray]:
    """(middle, end) of a two-bone chain from root ``a`` with bones ``l1``, ``l2`` reaching for
    ``c`` (brought within reach along a -> c where it is not), bent in the plane of the drawn
    middle ``b0``; (..., 3) each."""
    ac = c - a
    d = np.linalg.norm(ac, axis=-1, keepdims=True)
    u = ac / np.maximum(d, 1e-9)
    reach = np.clip(d, abs(l1 - l2) + 1e-6, l1 + l2 - 1e-6)
    end = a + u * reach
    x = (l1 * l1 - l2 * l2 + reach * reach) / (2.0 * reach)
    h = np.sqrt(np.maximum(l1 * l1 - x * x, 0.0))
    side = (b0 - a) - np.sum((b0 - a) * u, axis=-1, keepdims=True) * u
    s = np.linalg.norm(side, axis=-1, keepdims=True)
    mid = a + u * x + side / np.maximum(s, 1e-9) * h
    straight = a + u * l1  # a limb drawn straight has no plane to bend in: it stays straight
    return np.where(s > 1e-6, mid, straight), end


def set_bone_lengths(positions: np.ndarray, lengths: np.ndarray, given: np.ndarray) -> np.ndarray:
    """Fixed bones: each bone ``j -> parent(j)`` at ``lengths[j]``, from the pelvis outward. A
    leg (hip -> knee -> ankle) keeps its ankle where it is drawn and bends its knee, in the plane
    it is drawn in, to make both bones whole (:data:`LIMBS`); every other bone keeps its
    direction from its parent as placed.

    positions: (..., T, J, 3); lengths: (J,) metres, NaN (or 0) where a bone keeps its drawn
    length; given: (T, J) bool, entries kept as they are (a bone into a given joint keeps what
    the two ends make of it). Returns (..., T, J, 3) float32."""
    parents = np.asarray(CANONICAL.parents)
    src = np.asarray(positions, np.float32)
    out = src.copy()
    given = np.asarray(given, bool)
    reached = {}  # limb end -> where its two-bone chain puts it
    for j in range(1, src.shape[-2]):  # canonical joints are in topological order
        p = parents[j]
        placed = _along(out[..., p, :], src[..., j, :] - src[..., p, :], lengths[j])
        if j in LIMBS:
            root, end = LIMBS[j]
            l1, l2 = lengths[j], lengths[end]
            if np.isfinite(l1) and np.isfinite(l2) and l1 > 0 and l2 > 0:
                mid, reached[end] = _two_bone(out[..., root, :], src[..., j, :], src[..., end, :], l1, l2)
                placed = mid
        elif j in reached:
            mid_given = given[..., p, None]  # a given middle joint: the end follows it instead
            placed = np.where(mid_given, placed, reached[j])
        out[..., j, :] = np.where(given[..., j, None], src[..., j, :], placed) if given[..., j].any() else placed
    return out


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
