"""Human foot contacts and the floor, found from the data (no hard-coded offsets).

A foot is in (flat) contact in a frame when its ankle is near the ankle floor level (a low
percentile over both feet and the clip) and slower than a speed threshold, and its toe is
near the toe floor level: what a flat robot sole can hold. Toe-only support (heel off) is swing. Short gaps
and blips are closed / removed. Clips captured on a treadmill (root fixed, stance feet
sweeping backwards, like the CMU benchmark files) get their root travel back from the planted
feet before contact detection.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import binary_closing, binary_opening

FLOOR_PERCENTILE = 3.0


def floor_level(z: np.ndarray) -> float:
    """Floor level of one joint: a low percentile of its height. z: (T,) metres."""
    return float(np.percentile(z, FLOOR_PERCENTILE))


def _speed(p: np.ndarray, fps: float) -> np.ndarray:
    """(T,) horizontal speed of a (T, 3) track, m/s (central differences)."""
    if len(p) < 2:
        return np.zeros(len(p))
    return np.linalg.norm(np.gradient(p[:, :2], axis=0), axis=1) * fps


def detect_foot_contacts(
    ankle: np.ndarray,
    toe: np.ndarray | None,
    fps: float,
    height: float = 0.05,
    speed: float = 0.6,
    floor: tuple[float, float | None] | None = None,
) -> np.ndarray:
    """Contact flags of one human foot.

    Args:
        ankle: (T, 3) ankle locations, metres, z-up.
        toe: (T, 3) toe locations, or None when the source has no toe.
        fps: frames per second.
        height: a joint within this height of its floor level counts as low (m).
        speed: and slower than this (m/s) counts as planted.
        floor: (ankle, toe) floor levels shared by both feet (see :func:`floor_levels`);
            default: this foot's own.
    Returns:
        (T,) bool, True where the foot is on the floor.
    """
    points = [ankle] if toe is None else [ankle, toe]
    levels = floor if floor is not None else tuple(floor_level(p[:, 2]) for p in points)
    # A flat-footed contact (what a robot sole can hold): the heel (ankle) down and still,
    # and the toe down too where the source has one; toe-only support (heel off) is not one.
    contact = (ankle[:, 2] - levels[0] < height) & (_speed(ankle, fps) < speed)
    if toe is not None and levels[1] is not None:
        contact &= toe[:, 2] - levels[1] < height
    if len(contact) >= 5:
        contact = binary_closing(contact, structure=np.ones(3), border_value=0) | contact
        contact = binary_opening(contact, structure=np.ones(3))
    return contact


def floor_levels(ankles: list[np.ndarray], toes: list[np.ndarray]) -> tuple[float, float | None]:
    """Floor levels of the ankle and toe joints over both feet (the lower foot's level: a foot
    held up for the whole clip does not count as standing). Arrays are (T, 3)."""
    a = min(floor_level(p[:, 2]) for p in ankles)
    t = min(floor_level(p[:, 2]) for p in toes) if toes else None
    return a, t


def reconstruct_root_travel(positions: np.ndarray, foot_joints: list[int], fps: float) -> np.ndarray:
    """Give a treadmill clip its travel back: shift each frame so the lowest foot stays put.

    Args:
        positions: (T, J, 3) joint locations.
        foot_joints: indices of the joints that touch the floor (ankles, toes).
        fps: frames per second.
    Returns:
        (T, J, 3) positions with a horizontal per-frame offset added; unchanged when the clip
        already travels (root speed comparable to the planted-foot speed).
    """
    T = len(positions)
    if T < 10 or not foot_joints:
        return positions
    feet = positions[:, foot_joints]  # (T, F, 3)
    lowest = np.argmin(feet[:, :, 2], axis=1)
    vel = np.zeros((T, 2))
    d = np.diff(feet[:, :, :2], axis=0)  # (T-1, F, 2)
    vel[1:] = d[np.arange(T - 1), lowest[:-1]]
    planted_speed = np.median(np.linalg.norm(vel, axis=1)) * fps
    root_speed = np.median(np.linalg.norm(np.diff(positions[:, 0, :2], axis=0), axis=1)) * fps
    if planted_speed < 0.2 or root_speed > 0.25 * planted_speed:
        return positions
    offset = -np.cumsum(vel, axis=0)
    out = positions.copy()
    out[:, :, :2] += offset[:, None, :].astype(out.dtype)
    return out
