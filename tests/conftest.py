"""Shared fixtures: the read-only ../shared folder (skipped with a reason where absent)."""

import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

# Each stage's tests import their own helper module (hw_helpers, rt_helpers, ...) by name;
# with pytest's importlib import mode that needs the stage folders on sys.path.
for _stage in sorted(p for p in Path(__file__).parent.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))):
    if str(_stage) not in sys.path:
        sys.path.insert(0, str(_stage))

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
