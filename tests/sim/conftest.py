import pytest

from humotion.sim import scenarios
from humotion.sim.scene import build_sim_robot


@pytest.fixture(scope="session")
def sim():
    """The bundled humo20 as the physics check sees it."""
    return build_sim_robot("humo20")


@pytest.fixture(scope="session")
def standing(sim):
    return scenarios.standing(sim, seconds=1.5)


@pytest.fixture(scope="session")
def leaning(sim):
    """Feet planted, CoM led 8 cm forward: past the toes (the polygon reaches ~6 cm ahead)."""
    return scenarios.lean(sim, distance=0.08, seconds=2.5)
