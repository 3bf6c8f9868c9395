"""Fixtures for the retarget tests (robots and retargeters are built once per session)."""

import sys
from pathlib import Path

import pytest

# The test modules import their helpers (rt_helpers) by name, whatever pytest's import mode.
if str(Path(__file__).parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).parent))

from humotion.retarget.retarget import Retargeter
from humotion.retarget.robots import load_robot


@pytest.fixture(scope="session")
def humo20():
    return load_robot("humo20")


@pytest.fixture(scope="session")
def humo20_retargeter(humo20):
    return Retargeter(humo20)
