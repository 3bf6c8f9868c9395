"""PointJacobians: batched point Jacobians equal mj_jac's, on the bundled robot and the G1."""

import mink
import mujoco
import numpy as np
import pytest

from humotion.retarget.jacobians import PointJacobians
from humotion.retarget.limits import ik_model
from humotion.retarget.robots import load_robot


def _configuration(model, posture, rng):
    q = posture.copy()
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[:3] += rng.normal(size=3) * 0.1
    q[7:] += rng.normal(size=model.nq - 7) * 0.4
    return mink.Configuration(model, q)


@pytest.fixture(params=["humo20", "g1"])
def robot(request, humo20):
    if request.param == "humo20":
        return humo20
    request.getfixturevalue("shared")  # the G1 lives in ../shared
    return load_robot("g1")


def test_point_jacobians_equal_mj_jac(robot):
    model = ik_model(robot)
    rng = np.random.default_rng(0)
    pj = PointJacobians(model)
    ref = np.zeros((3, model.nv))
    for _ in range(5):
        conf = _configuration(model, robot.posture(), rng)
        bodies = rng.integers(0, model.nbody, 16)  # the world body (0) included: zero rows
        points = conf.data.xpos[bodies] + rng.normal(size=(16, 3)) * 0.1
        directions = rng.normal(size=(16, 3))
        J = pj(conf.data, bodies, points)
        along = pj.along(conf.data, bodies, points, directions)
        for k in range(16):
            mujoco.mj_jac(model, conf.data, ref, None, points[k], int(bodies[k]))
            np.testing.assert_allclose(J[k], ref, atol=1e-12)
            np.testing.assert_allclose(along[k], directions[k] @ ref, atol=1e-12)
    assert (pj(conf.data, np.zeros(1, int), points[:1]) == 0).all()
