"""Helpers for the retarget tests: constructed human motions, shared robots."""

import numpy as np
import pytest

from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS
from humotion.motion.motion import Motion
from humotion.retarget.retarget import stand_motion
from humotion.retarget.robots import load_robot

J = {n: i for i, n in enumerate(CANONICAL_JOINTS)}


def shared_robot(name: str):
    from humotion.motion.datasets import shared_root

    if shared_root() is None:
        pytest.skip("../shared is absent")
    return load_robot(name)


def standing(frames=45, fps=30.0) -> np.ndarray:
    """(T, 21, 3) canonical standing pose, arms down, repeated."""
    return stand_motion(frames, fps).positions.astype(np.float64).copy()


def motion_from(positions, fps=30.0, mask=None) -> Motion:
    return Motion(np.asarray(positions, np.float32), fps, CANONICAL, mask=mask, source="constructed")
