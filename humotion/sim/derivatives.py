"""Finite-difference velocities and accelerations of a qpos trajectory.

Velocities come from :func:`mujoco.mj_differentiatePos` between neighbouring frames (so the
free joint's quaternion is differentiated on the sphere), central in the interior and
one-sided at the ends; accelerations are the central difference of those velocities.
"""

from __future__ import annotations

import mujoco
import numpy as np


def velocities(model: mujoco.MjModel, qpos: np.ndarray, fps: float) -> np.ndarray:
    """(T, nv) generalized velocities of ``qpos`` (T, nq) sampled at ``fps``."""
    qpos = np.asarray(qpos, float)
    T = len(qpos)
    if T < 2:
        return np.zeros((T, model.nv))
    dt = 1.0 / fps
    step = np.zeros((T - 1, model.nv))
    for t in range(T - 1):
        mujoco.mj_differentiatePos(model, step[t], dt, qpos[t], qpos[t + 1])
    qvel = np.empty((T, model.nv))
    qvel[0], qvel[-1] = step[0], step[-1]
    qvel[1:-1] = 0.5 * (step[:-1] + step[1:])
    return qvel


def accelerations(qvel: np.ndarray, fps: float) -> np.ndarray:
    """(T, nv) accelerations: the time derivative of ``qvel`` (T, nv)."""
    if len(qvel) < 2:
        return np.zeros_like(qvel)
    return np.gradient(qvel, 1.0 / fps, axis=0)


def smooth(x: np.ndarray, fps: float, window_s: float) -> np.ndarray:
    """Savitzky-Golay smoothing (quadratic) of ``x`` (T, ...) along time; a no-op for window 0."""
    from scipy.signal import savgol_filter

    n = int(round(window_s * fps)) | 1
    if window_s <= 0 or n < 5 or len(x) < n:
        return np.asarray(x, float)
    return savgol_filter(np.asarray(x, float), n, 2, axis=0, mode="interp")
