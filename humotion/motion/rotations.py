"""Rotation helpers on stacked arrays (no per-frame Python loops).

All matrices act on column vectors: ``v_world = R @ v_local``. The conversions call
:class:`scipy.spatial.transform.Rotation`, except :func:`quat_from_matrix`, which stays
hand-written because it is faster at every size its callers use (``benchmarks/rotations.py``).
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
    if axis not in ("X", "Y", "Z"):
        raise ValueError(f"axis must be X, Y or Z, got {axis!r}")
    angle = np.asarray(angle, np.float64)
    R = _rotation().from_euler(axis.lower(), angle.reshape(-1, 1)).as_matrix()
    return R.reshape(angle.shape + (3, 3))


def expmap_to_matrix(r: np.ndarray) -> np.ndarray:
    """Rotation matrices of axis-angle vectors.

    Args:
        r: (T, 3) axis-angle (exponential map) vectors, radians.
    Returns:
        (T, 3, 3) float64 rotation matrices.
    """
    r = np.asarray(r, np.float64)
    return _rotation().from_rotvec(r.reshape(-1, 3)).as_matrix().reshape(r.shape[:-1] + (3, 3))


# Source y-up frames (x left or right, z forward) -> ours: x forward, y left, z up.
# A cyclic permutation (X, Y, Z) -> (Z, X, Y), so handedness is kept.
Y_UP_TO_Z_UP = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0]], np.float64)


def quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions, w x y z with w >= 0, of (N, 3, 3) rotation matrices.

    Shepperd's method: each quaternion is computed from the largest of its four components,
    the other three from the off-diagonal sums, so no branch divides by a small number.
    Hand-written, not scipy's ``Rotation.from_matrix(R).as_quat()`` (reordered to w x y z,
    sign fixed): scipy took 1.1-1.6x as long for 1 and 8 matrices and 3.1-3.4x for 3000 on
    this 2-core machine (``benchmarks/rotations.py``); ``retarget.targets`` converts every
    target frame with it."""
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
    return _rotation().from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # scipy takes x y z w


def _rotation():
    # scipy's Rotation is imported on first use: reading a BVH or a plan should not pay ~0.9 s
    # of scipy import before it needs a rotation (humotion inspect).
    from scipy.spatial.transform import Rotation

    return Rotation
