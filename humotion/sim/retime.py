"""Time-stretching a plan: slow chosen segments down, keeping the frame rate.

Each interval between frames t and t+1 gets a duration factor (1: unchanged, 2: twice as
long); the plan is then resampled at the original fps along the new time line, interpolating
on the configuration manifold (:func:`mujoco.mj_differentiatePos` /
:func:`mujoco.mj_integratePos`, so the free joint's quaternion stays a unit quaternion).
Speeds in a segment stretched by f drop by f, accelerations (and so inertial torques) by f^2.
"""

from __future__ import annotations

import mujoco
import numpy as np


def segment_factors(T: int, fps: float, mask: np.ndarray, factor: float, pad_s: float) -> np.ndarray:
    """(T-1,) interval factors: ``factor`` on intervals touching a True frame of ``mask`` (T,),
    widened by ``pad_s`` on each side with a cosine ramp back to 1."""
    f = np.ones(max(T - 1, 0))
    hit = np.flatnonzero(np.asarray(mask, bool))
    if len(hit) == 0 or T < 2:
        return f
    pad = max(int(round(pad_s * fps)), 1)
    idx = np.arange(T - 1)
    dist = np.min(np.abs(idx[:, None] - hit[None, :]), axis=1).astype(float)
    w = np.where(dist <= pad, 1.0, np.clip(1.0 - (dist - pad) / pad, 0.0, 1.0))
    w = np.where(w < 1.0, 0.5 - 0.5 * np.cos(np.pi * w), 1.0)
    return 1.0 + (factor - 1.0) * w


def stretch(model: mujoco.MjModel, qpos: np.ndarray, fps: float, factors: np.ndarray) -> np.ndarray:
    """(T', nq) plan ``qpos`` (T, nq) resampled at ``fps`` after scaling each interval's
    duration by ``factors`` (T-1,)."""
    qpos = np.asarray(qpos, float)
    T = len(qpos)
    if T < 2:
        return qpos.copy()
    factors = np.asarray(factors, float)
    t_src = np.concatenate([[0.0], np.cumsum(factors)])  # in frames of the new time line
    n_new = int(np.floor(t_src[-1] + 1e-9)) + 1
    out = np.empty((n_new, model.nq))
    dq = np.zeros(model.nv)
    for k in range(n_new):
        i = int(np.clip(np.searchsorted(t_src, k, side="right") - 1, 0, T - 2))
        u = float(np.clip((k - t_src[i]) / factors[i], 0.0, 1.0))
        mujoco.mj_differentiatePos(model, dq, 1.0, qpos[i], qpos[i + 1])
        q = qpos[i].copy()
        mujoco.mj_integratePos(model, q, dq, u)
        out[k] = q
    return out


def source_times(factors: np.ndarray, fps: float, n_new: int) -> np.ndarray:
    """(n_new,) time in the original plan (s) of each frame of the stretched plan."""
    factors = np.asarray(factors, float)
    if len(factors) == 0:
        return np.zeros(n_new)
    t_src = np.concatenate([[0.0], np.cumsum(factors)])
    k = np.arange(n_new)
    i = np.clip(np.searchsorted(t_src, k, side="right") - 1, 0, len(factors) - 1)
    u = np.clip((k - t_src[i]) / factors[i], 0.0, 1.0)
    return (i + u) / fps
