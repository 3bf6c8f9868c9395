"""Pacing between keys: the path a motion takes from one key to the next, at an even pace.

A synthesized motion often rushes from one key to the next and then waits (the model reaches
the raised-hand pose 0.4 s into a 1 s interval). A robot following that timing needs several
times its servos' speed, and a joint-space IK that must jump a large step per frame takes a
detour through another arm configuration. The keys ask for a pose at a time, not for the
model's timing between them, so each interval between two keys is re-timed along its own path:
the path's length (all joint locations together) is covered with an eased profile (smoothstep:
at rest at the keys, 1.5x the mean pace in the middle). The path and the keys stay exactly.

Shapes: T frames, J joints, K keys.
"""

from __future__ import annotations

import numpy as np

from humotion.motion.motion import Motion


def eased_source(arc: np.ndarray, key_frames: np.ndarray) -> np.ndarray:
    """(T,) fractional input frame that each output frame shows, for a path of cumulative
    length ``arc`` (T,) covered at an eased pace between consecutive ``key_frames`` (K,)."""
    T = len(arc)
    source = np.arange(T, dtype=float)
    keys = [int(k) for k in np.unique(np.clip(np.asarray(key_frames, int), 0, T - 1))]
    for a, b in zip(keys[:-1], keys[1:]):
        if b - a < 2 or arc[b] - arc[a] < 1e-9:
            continue
        u = (np.arange(a, b + 1) - a) / (b - a)
        want = arc[a] + (arc[b] - arc[a]) * u * u * (3.0 - 2.0 * u)
        seg = arc[a:b + 1] + np.arange(b - a + 1) * 1e-12  # strictly increasing for interp
        source[a + 1:b] = a + np.interp(want[1:-1], seg, np.arange(b - a + 1))
    return source


def pace_between_keys(motion: Motion, key_frames: np.ndarray) -> Motion:
    """``motion`` with each interval between consecutive keys re-timed to an eased pace along
    its own path (positions (T, J, 3) linearly interpolated between frames; the key frames
    themselves unchanged)."""
    p = motion.positions.astype(np.float64)
    T = len(p)
    if T < 3 or len(key_frames) < 2:
        return motion
    step = np.linalg.norm(np.diff(p, axis=0), axis=2).sum(axis=1)
    source = eased_source(np.concatenate([[0.0], np.cumsum(step)]), key_frames)
    i = np.minimum(np.floor(source).astype(int), T - 2)
    w = (source - i)[:, None, None]
    paced = (1.0 - w) * p[i] + w * p[i + 1]
    out = Motion(paced.astype(np.float32), motion.fps, motion.skeleton, action=motion.action,
                 mask=motion.mask, source=motion.source)
    return out
