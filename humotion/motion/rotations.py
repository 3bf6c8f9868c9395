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


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions, w x y z with w >= 0, of (N, 3, 3) rotation matrices.

    Shepperd's method: each quaternion is computed from the largest of its four components,
    the other three from the off-diagonal sums, so no branch divides by a small number."""
    R = np.asarray(R, float).reshape(-1, 3, 3)
    m00, m11, m22 = R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]
    d = np.stack([m00 + m11 + m22, m00 - m11 - m22, -m00 + m11 - m22, -m00 - m11 + m22], axis=1)
    k = np.argmax(d, axis=1)
    big = 0.5 * np.sqrt(np.maximum(1.0 + d[np.arange(len(R)), k], 1e-12))  # the largest component
    f = 0.25 / big
    s21, s12 = R[:, 2, 1], R[:, 1, 2]
    s02, s20 = R[:, 0, 2], R[:, 2, 0]
    s10, s01 = R[:, 1, 0], R[:, 0, 1]
    q = np.empty((len(R), 4))
    cases = (
        (big, (s21 - s12) * f, (s02 - s20) * f, (s10 - s01) * f),
        ((s21 - s12) * f, big, (s01 + s10) * f, (s02 + s20) * f),
        ((s02 - s20) * f, (s01 + s10) * f, big, (s12 + s21) * f),
        ((s10 - s01) * f, (s02 + s20) * f, (s12 + s21) * f, big),
    )
    for c, comps in enumerate(cases):
        sel = k == c
        if sel.any():
            q[sel] = np.stack([x[sel] for x in comps], axis=1)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices of (N, 4) quaternions w x y z (normalised here)."""
    q = np.asarray(q, float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], axis=1).reshape(-1, 3, 3)
