"""Rotation helpers on stacked arrays (no per-frame Python loops).

All matrices act on column vectors: ``v_world = R @ v_local``.
"""

from __future__ import annotations

import numpy as np


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a principal axis.

    Args:
        axis: "X", "Y" or "Z".
        angle: (T,) radians.
    Returns:
        (T, 3, 3) float64.
    """
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(c), np.zeros_like(c)
    if axis == "X":
        rows = [[one, zero, zero], [zero, c, -s], [zero, s, c]]
    elif axis == "Y":
        rows = [[c, zero, s], [zero, one, zero], [-s, zero, c]]
    elif axis == "Z":
        rows = [[c, -s, zero], [s, c, zero], [zero, zero, one]]
    else:
        raise ValueError(f"axis must be X, Y or Z, got {axis!r}")
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def expmap_to_matrix(r: np.ndarray) -> np.ndarray:
    """Rodrigues' formula.

    Args:
        r: (T, 3) axis-angle (exponential map) vectors, radians.
    Returns:
        (T, 3, 3) float64 rotation matrices.
    """
    r = np.asarray(r, np.float64)
    theta = np.linalg.norm(r, axis=-1, keepdims=True)
    k = np.divide(r, theta, out=np.zeros_like(r), where=theta > 1e-12)
    K = np.zeros(r.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    th = theta[..., None]
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


# Source y-up frames (x left or right, z forward) -> ours: x forward, y left, z up.
# A cyclic permutation (X, Y, Z) -> (Z, X, Y), so handedness is kept.
Y_UP_TO_Z_UP = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], np.float64)
