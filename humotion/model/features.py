"""World joint locations <-> the per-frame feature vector the CVAE learns.

The paper uses root-relative 3-D joint locations (global orientation kept). A humanoid also
needs to know where its pelvis travels, so the pelvis slot carries the root trajectory:

* ``origin``: the pelvis location at a reference frame ``t0`` (the first frame whose pelvis
  is given); ``yaw``: the heading at ``t0`` (from the hip line), so every window starts facing
  +x. Orientation changes *within* the window are kept.
* joint 0 (pelvis), by ``root`` mode:
  ``"velocity"`` (default): ``R(-yaw) (p_pelvis(t) - p_pelvis(t - 1))``, 0 at t = 0 -- the
  trajectory relative to ``t0`` is its running sum; ``"position"``:
  ``R(-yaw) (p_pelvis(t) - origin)``; ``"none"``: all zeros (root trajectory not synthesized);
* joint j > 0: ``R(-yaw) (p_j(t) - p_pelvis(t))`` -- root-relative locations.

A feature entry is known only where its joint *and* the pelvis of that frame are given (a
root velocity also needs the previous frame's pelvis).
Shapes: positions ``(..., T, J, 3)`` metres z-up; features the same shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humotion.motion.canonical import CANONICAL_JOINTS

PELVIS = CANONICAL_JOINTS.index("pelvis")
L_HIP = CANONICAL_JOINTS.index("l_hip")
R_HIP = CANONICAL_JOINTS.index("r_hip")


@dataclass
class Frame:
    """Where a window's features are anchored: ``origin`` (3,) metres, the pelvis at frame
    ``t0``, and ``yaw`` radians."""

    origin: np.ndarray
    yaw: float
    t0: int = 0


ROOT_MODES = ("velocity", "position", "none")


def _mode(root) -> str:
    if root is True:
        return "position"
    if root is False or root is None:
        return "none"
    if root not in ROOT_MODES:
        raise ValueError(f"root mode must be one of {ROOT_MODES}, got {root!r}")
    return root


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], np.float64)


def heading(positions_t: np.ndarray) -> float:
    """Yaw (radians) the figure faces in one frame (J, 3): the hip line l_hip - r_hip points
    to the figure's left, +90 degrees from its facing direction."""
    v = positions_t[L_HIP] - positions_t[R_HIP]
    return float(np.arctan2(v[1], v[0]) - np.pi / 2)


def anchor(positions: np.ndarray, mask: np.ndarray) -> Frame:
    """Reference frame of one window: positions (T, J, 3), mask (T, J) bool.

    The origin is the pelvis at the first frame it is given; the yaw comes from the first
    frame with pelvis and both hips given (0 when there is none). A window with no given
    pelvis is anchored at the mean of its given joints (or the world origin).
    """
    pelvis_given = np.flatnonzero(mask[:, PELVIS])
    t0 = int(pelvis_given[0]) if pelvis_given.size else 0
    if pelvis_given.size:
        origin = positions[t0, PELVIS].astype(np.float64)
    elif mask.any():
        origin = positions[mask].mean(axis=0).astype(np.float64)
    else:
        origin = np.zeros(3)
    hips = np.flatnonzero(mask[:, PELVIS] & mask[:, L_HIP] & mask[:, R_HIP])
    yaw = heading(positions[hips[0]]) if hips.size else 0.0
    return Frame(origin, yaw, t0)


def to_features(positions: np.ndarray, mask: np.ndarray, frame: Frame, root="velocity"):
    """World locations -> features.

    Args:
        positions: (T, J, 3) metres; mask: (T, J) bool given entries.
        frame: the window's anchor; root: "velocity", "position" or "none" (see above).
    Returns:
        (features (T, J, 3) float32, known (T, J) bool); unknown entries hold 0.
    """
    mode = _mode(root)
    R = _rot_z(-frame.yaw)
    p = np.where(mask[..., None], positions, 0.0).astype(np.float64)
    pelvis = p[:, PELVIS:PELVIS + 1]
    f = p - pelvis
    known = mask & mask[:, PELVIS:PELVIS + 1]
    if mode == "position":
        f[:, PELVIS] = pelvis[:, 0] - frame.origin
    elif mode == "velocity":
        f[0, PELVIS] = 0.0
        f[1:, PELVIS] = pelvis[1:, 0] - pelvis[:-1, 0]
        known[1:, PELVIS] &= mask[:-1, PELVIS]
    else:
        f[:, PELVIS] = 0.0
        known[:, PELVIS] = True
    f = f @ R.T
    f[~known] = 0.0
    return f.astype(np.float32), known


def from_features(features: np.ndarray, frame: Frame, root="velocity", pelvis: np.ndarray | None = None) -> np.ndarray:
    """Features (..., T, J, 3) -> world locations (..., T, J, 3) float32.

    With root velocities the pelvis path is their running sum, anchored so that frame ``t0``
    sits at ``origin``. Without the root trajectory, ``pelvis`` (T, 3) world pelvis
    locations must be given.
    """
    mode = _mode(root)
    R = _rot_z(frame.yaw)
    f = features.astype(np.float64) @ R.T
    if mode == "position":
        world_pelvis = f[..., PELVIS:PELVIS + 1, :] + frame.origin
    elif mode == "velocity":
        v = f[..., PELVIS:PELVIS + 1, :].copy()
        v[..., 0, :, :] = 0.0
        c = np.cumsum(v, axis=-3)
        world_pelvis = c - c[..., frame.t0:frame.t0 + 1, :, :] + frame.origin
    else:
        if pelvis is None:
            raise ValueError("without the root trajectory the pelvis path must be given")
        world_pelvis = np.broadcast_to(pelvis[:, None, :], f[..., :1, :].shape)
    out = f + world_pelvis
    out[..., PELVIS, :] = world_pelvis[..., 0, :]
    return out.astype(np.float32)


def fill_pelvis(positions: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Pelvis path (T, 3) interpolated linearly between the frames where it is given (held
    before the first and after the last); the world origin where it is never given. Used when
    the root trajectory is not synthesized."""
    T = positions.shape[0]
    given = np.flatnonzero(mask[:, PELVIS])
    if given.size == 0:
        return np.zeros((T, 3), np.float32)
    t = np.arange(T)
    return np.stack([np.interp(t, given, positions[given, PELVIS, k]) for k in range(3)], axis=1).astype(np.float32)
