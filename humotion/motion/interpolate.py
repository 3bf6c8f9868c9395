"""Fill a masked motion by interpolating between the frames where each joint is given.

The non-learned baseline (and the fallback when no model checkpoint is installed): the
pelvis is interpolated in world space, every other joint relative to the pelvis, with
shape-preserving cubic (PCHIP) curves; values are held before the first and after the last
given frame. A joint never given takes its offset from the pelvis in ``rest`` (default: the
canonical standing pose).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from humotion.motion.motion import Motion


def _fill_track(values: np.ndarray, given: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """values: (T, 3); given: (T,) bool -> (T, 3) filled track."""
    T = values.shape[0]
    idx = np.flatnonzero(given)
    if idx.size == 0:
        return np.broadcast_to(fallback, (T, 3)).copy()
    if idx.size == 1:
        return np.broadcast_to(values[idx[0]], (T, 3)).copy()
    t = np.arange(T)
    out = PchipInterpolator(idx, values[idx], axis=0, extrapolate=False)(np.clip(t, idx[0], idx[-1]))
    return out


def interpolate_missing(partial: Motion, rest: np.ndarray | None = None) -> Motion:
    """Complete ``partial`` (any skeleton whose joint 0 is the pelvis/root).

    Args:
        partial: Motion whose mask marks given entries, positions (T, J, 3).
        rest: (J, 3) pose giving the offsets of never-given joints from the root; default the
            canonical standing pose (only for the canonical skeleton).
    Returns:
        Motion with every entry filled (mask all True); given entries are unchanged, bit for bit.
    """
    if rest is None:
        from humotion.motion.poses import rest_pose

        rest = rest_pose()
    pos, mask = partial.positions.astype(np.float64), partial.mask
    root = _fill_track(pos[:, 0], mask[:, 0], rest[0])
    out = np.empty_like(pos)
    out[:, 0] = root
    for j in range(1, pos.shape[1]):
        rel = pos[:, j] - root
        given = mask[:, j]
        out[:, j] = root + _fill_track(rel, given, rest[j] - rest[0])
    out = out.astype(np.float32)
    out[mask] = partial.positions[mask]
    result = partial.copy()
    result.positions = out
    result.mask = np.ones_like(mask)
    result.source = f"interpolated({partial.source})"
    return result
