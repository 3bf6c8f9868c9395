"""CollisionLimit and the IK model: the displacement bound, push-out, the floor and sole corners."""

import mink
import mujoco
import numpy as np
import pytest

from humotion.retarget.limits import FLOOR_GEOM, SOLE_CORNER, CollisionLimit, ik_model


@pytest.fixture(scope="module")
def model(humo20):
    return ik_model(humo20)


def test_ik_model_has_a_floor_and_four_corners_per_foot(model, humo20):
    assert model.geom(FLOOR_GEOM).type == mujoco.mjtGeom.mjGEOM_PLANE
    corners = [model.geom(g).name for g in range(model.ngeom) if model.geom(g).name.startswith(SOLE_CORNER)]
    assert len(corners) == 8
    assert model.nq == humo20.model.nq  # same qpos layout as the robot


def _thighs_limit(model, margin=0.01):
    return CollisionLimit(model, [([(["l_thigh"], ["r_thigh"])], margin, 0.05, 0.5)])


def test_bound_is_a_displacement_independent_of_dt(model, humo20):
    conf = mink.Configuration(model, humo20.posture())
    lim = _thighs_limit(model)
    a = lim.compute_qp_inequalities(conf, 1 / 30)
    b = lim.compute_qp_inequalities(conf, 1 / 120)
    assert a.G.shape == (1, model.nv)
    np.testing.assert_allclose(a.h, b.h)
    d = mujoco.mj_geomDistance(model, conf.data, model.geom("l_thigh").id, model.geom("r_thigh").id, 1.0, None)
    assert a.h[0] == pytest.approx(0.5 * (d - 0.01))
    # mink's own limit divides by dt: at 30 fps it would allow 30x that displacement.
    raw = mink.CollisionAvoidanceLimit(model, [(["l_thigh"], ["r_thigh"])], gain=0.5, minimum_distance_from_collisions=0.01,
                                       collision_detection_distance=0.05).compute_qp_inequalities(conf, 1 / 30)
    assert np.nanmin(raw.h) == pytest.approx(30 * a.h[0])


def test_pair_inside_the_margin_must_separate(model, humo20):
    q = humo20.posture()
    q[model.joint("l_hip_roll").qposadr[0]] = 0.3
    q[model.joint("r_hip_roll").qposadr[0]] = -0.3
    conf = mink.Configuration(model, q)
    c = _thighs_limit(model, margin=0.05).compute_qp_inequalities(conf, 1 / 30)
    assert c.h[0] < 0  # negative bound: the distance has to grow


def test_far_pairs_add_no_rows(model, humo20):
    conf = mink.Configuration(model, humo20.posture())
    lim = CollisionLimit(model, [([(["head"], ["l_foot_wide"])], 0.01, 0.05, 0.5)])
    assert lim.compute_qp_inequalities(conf, 1 / 30).inactive
