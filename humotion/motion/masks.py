"""Masks for the synthesis tasks of the seed paper (Cai et al. 2021, Fig. 1).

Every mask is a ``(T, J)`` bool array, True where the joint location is *given* (visible)
and False where the model must synthesize it.
"""

from __future__ import annotations

import numpy as np

from humotion.errors import InputError

TASKS = ("prediction", "completion", "interpolation", "recovery")


def _check(T: int, J: int) -> None:
    if T < 1 or J < 1:
        raise InputError(f"mask needs T >= 1 and J >= 1, got T={T}, J={J}")


def prediction_mask(T: int, J: int, k: int) -> np.ndarray:
    """The first ``k`` frames given, the rest to predict."""
    _check(T, J)
    if not 0 <= k <= T:
        raise InputError(f"k must be in [0, {T}], got {k}", field="k")
    m = np.zeros((T, J), bool)
    m[:k] = True
    return m


def completion_mask(T: int, J: int, gap: int, start: int | None = None) -> np.ndarray:
    """Completion / in-betweening: a gap of ``gap`` frames missing, centred when ``start`` is
    None, else starting at frame ``start``."""
    _check(T, J)
    if not 0 <= gap <= T:
        raise InputError(f"gap must be in [0, {T}], got {gap}", field="gap")
    start = (T - gap) // 2 if start is None else start
    if not 0 <= start <= T - gap:
        raise InputError(f"gap [{start}, {start + gap}) does not fit in {T} frames", field="start")
    m = np.ones((T, J), bool)
    m[start:start + gap] = False
    return m


def interpolation_mask(T: int, J: int, key_frames) -> np.ndarray:
    """Sparse keyframes given (all joints), everything between them missing."""
    _check(T, J)
    keys = np.asarray(list(key_frames), int)
    if keys.size and (keys.min() < 0 or keys.max() >= T):
        raise InputError(f"key frames must lie in [0, {T})", field="key_frames")
    m = np.zeros((T, J), bool)
    m[keys] = True
    return m


def recovery_mask(rng: np.random.Generator, T: int, J: int, joint_ratio: float = 0.3, frame_ratio: float = 0.5) -> np.ndarray:
    """Spatial-temporal recovery: a random ``joint_ratio`` of the joints missing on a random
    ``frame_ratio`` of the frames."""
    _check(T, J)
    m = np.ones((T, J), bool)
    frames = rng.random(T) < frame_ratio
    joints = rng.random(J) < joint_ratio
    if not joints.any():
        joints[rng.integers(J)] = True
    m[np.ix_(frames, joints)] = False
    return m


def random_task_mask(rng: np.random.Generator, T: int, J: int) -> np.ndarray:
    """A training mask: one of the four tasks, drawn uniformly, with random parameters."""
    task = TASKS[rng.integers(len(TASKS))]
    if task == "prediction":
        return prediction_mask(T, J, int(rng.integers(max(1, T // 8), max(2, T // 2))))
    if task == "completion":
        gap = int(rng.integers(max(1, T // 8), max(2, (3 * T) // 4)))
        return completion_mask(T, J, gap, start=int(rng.integers(1, max(2, T - gap))))
    if task == "interpolation":
        step = int(rng.integers(4, max(5, T // 3)))
        keys = np.arange(int(rng.integers(step)), T, step)
        keys = np.union1d(keys, [0, T - 1]) if rng.random() < 0.5 else keys
        return interpolation_mask(T, J, keys)
    return recovery_mask(rng, T, J, joint_ratio=float(rng.uniform(0.1, 0.6)), frame_ratio=float(rng.uniform(0.2, 1.0)))


def missing_ratio(mask: np.ndarray) -> float:
    """Share of (frame, joint) entries to synthesize."""
    return float(1.0 - np.asarray(mask, bool).mean())
