"""Shared fixtures: the read-only ../shared folder (skipped with a reason where absent)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from humotion.motion.datasets import shared_root


@pytest.fixture(scope="session")
def shared():
    root = shared_root()
    if root is None:
        pytest.skip("../shared is absent: real mocap and robot files are not available here")
    return root


@pytest.fixture(scope="session")
def shared_data(shared):
    return shared / "data"
