"""Fixtures for the retarget tests (robots and retargeters are built once per session)."""

import pytest

from humotion.retarget.retarget import Retargeter
from humotion.retarget.robots import load_robot


@pytest.fixture(scope="session")
def humo20():
    return load_robot("humo20")


@pytest.fixture(scope="session")
def humo20_retargeter(humo20):
    return Retargeter(humo20)
