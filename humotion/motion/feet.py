"""Planted feet: a foot that the keyframes hold still does not wander between them.

A generative model fills the frames between keys well for the arms and torso, but its feet
drift and hover by a few centimetres where a person would stand still; a robot following
them shifts its weight and bends its knees for nothing, and loses its balance. Between two
consecutive keys that put a foot in the same place (within a tolerance), a person keeps it
there: :func:`planted_intervals` finds those spans from the keys, and :func:`plant_feet` holds
the ankle and toe on the line between the two keys' locations (exactly each key's at its
frame) and re-solves the knee so the thigh and shin keep their lengths.

Canonical skeleton only (:mod:`humotion.motion.canonical`); positions are metres, z-up.
"""

from __future__ import annotations

import numpy as np

from humotion.motion.canonical import CANONICAL_INDEX, CANONICAL_JOINTS
from humotion.motion.motion import Motion

J = CANONICAL_INDEX
LEGS = (("l_hip", "l_knee", "l_ankle", "l_toe"), ("r_hip", "r_knee", "r_ankle", "r_toe"))


def planted_intervals(keys: Motion, tolerance: float = 0.01) -> np.ndarray:
    """Frames in which each foot is held still by the keys.

    Args:
        keys: the keyframes as a masked canonical Motion (positions (T, 21, 3), mask (T, 21)
            True where a key gives a joint), e.g. ``Keyframes.to_partial_motion()``.
        tolerance: two keys hold a foot still when its ankle and toe move less than this (m).
    Returns:
        (T, 2) bool, left and right foot: True from a key frame through the next key frame that
        gives the foot within ``tolerance`` of the same place (keys not giving the foot are
        skipped over).
    """
    T = keys.num_frames
    out = np.zeros((T, 2), bool)
    for side, (_, _, ankle, toe) in enumerate(LEGS):
        a, b = J[ankle], J[toe]
        frames = np.flatnonzero(keys.mask[:, a] & keys.mask[:, b])
        for f0, f1 in zip(frames[:-1], frames[1:]):
            moved = max(np.linalg.norm(keys.positions[f1, a] - keys.positions[f0, a]),
                        np.linalg.norm(keys.positions[f1, b] - keys.positions[f0, b]))
            if moved < tolerance:
                out[f0:f1 + 1, side] = True
    return out


def plant_feet(motion: Motion, planted: np.ndarray) -> Motion:
    """Hold planted feet still.

    Over each run of planted frames of a foot, the ankle and toe move on the straight line from
    their location at the run's first frame to that at its last (for runs from
    :func:`planted_intervals`, two keys: both stay exact), and the knee is placed by two-bone
    IK: thigh and shin keep their lengths at the run's first frame, and the knee stays in the
    plane the motion bends it in.

    Args:
        motion: canonical Motion, positions (T, 21, 3).
        planted: (T, 2) bool, left and right foot.
    Returns:
        A new Motion (same fps, skeleton, mask and labels).
    """
    if tuple(motion.skeleton.names) != tuple(CANONICAL_JOINTS):
        raise ValueError("plant_feet needs a canonical-skeleton motion (see humotion.motion.canonical)")
    planted = np.asarray(planted, bool)
    if planted.shape != (motion.num_frames, 2):
        raise ValueError(f"planted must be ({motion.num_frames}, 2), got {planted.shape}")
    p = motion.positions.astype(np.float64).copy()
    for side, (hip, knee, ankle, toe) in enumerate(LEGS):
        for a, b in _runs(planted[:, side]):
            if b == a:
                continue
            s = np.linspace(0.0, 1.0, b - a + 1)[:, None]
            for j in (J[ankle], J[toe]):
                p[a:b + 1, j] = (1 - s) * p[a, j] + s * p[b, j]
            thigh = np.linalg.norm(p[a, J[knee]] - p[a, J[hip]])
            shin = np.linalg.norm(p[a, J[ankle]] - p[a, J[knee]])
            p[a:b + 1, J[knee]] = two_bone_knee(p[a:b + 1, J[hip]], p[a:b + 1, J[ankle]],
                                                p[a:b + 1, J[knee]], thigh, shin)
    out = motion.copy()
    out.positions = p.astype(np.float32)
    return out


def two_bone_knee(hip: np.ndarray, ankle: np.ndarray, knee: np.ndarray, thigh: float, shin: float) -> np.ndarray:
    """Knee locations (N, 3) that give the thigh and shin their lengths between ``hip`` and
    ``ankle`` (N, 3), bent towards where ``knee`` (N, 3) is (straight where out of reach)."""
    d = ankle - hip
    D = np.linalg.norm(d, axis=1, keepdims=True)
    axis = d / np.maximum(D, 1e-9)
    reach = np.clip(D, abs(thigh - shin) + 1e-9, thigh + shin)
    x = (thigh**2 - shin**2 + reach**2) / (2 * reach)  # along the hip-ankle axis
    r = np.sqrt(np.maximum(thigh**2 - x**2, 0.0))  # away from it
    bend = knee - hip
    bend -= (bend * axis).sum(axis=1, keepdims=True) * axis
    n = np.linalg.norm(bend, axis=1, keepdims=True)
    forward = np.cross(axis, [0.0, 1.0, 0.0])  # a straight leg: bend forward (+x for a vertical leg)
    bend = np.where(n > 1e-6, bend / np.maximum(n, 1e-12), forward / np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-12))
    return hip + x * axis + r * bend


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) frame of each run of True."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))
