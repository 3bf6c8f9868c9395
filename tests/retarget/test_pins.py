"""FootPinTask as an equality constraint: the pinned sole keeps x, y and heading (and height)."""

import mink
import numpy as np
import pytest

from humotion.retarget.ik import SOLVER
from humotion.retarget.limits import ik_model
from humotion.retarget.pins import FootPinTask


def test_pinned_foot_holds_while_the_base_is_pulled_away(humo20):
    m = ik_model(humo20)
    conf = mink.Configuration(m, humo20.posture())
    pin = FootPinTask(m, "l_foot", "site")
    pin.target = pin.current(conf.data)
    pin.height = float(conf.data.site("l_foot").xpos[2])
    start = conf.data.site("l_foot").xpos.copy()
    pull = mink.FrameTask("body_link", "body", position_cost=1.0, orientation_cost=0.0)
    pull.set_target_from_configuration(conf)
    T = pull.transform_target_to_world
    pull.set_target(mink.SE3.from_rotation_and_translation(T.rotation(), T.translation() + [0.03, 0.02, -0.01]))
    for _ in range(10):
        v = mink.solve_ik(conf, [pull], 1 / 30, SOLVER, damping=1e-3, limits=[mink.ConfigurationLimit(m)],
                          constraints=[pin])
        conf.integrate_inplace(v, 1 / 30)
    moved = conf.data.body("body_link").xpos
    assert moved[0] > 0.01  # the base did follow
    np.testing.assert_allclose(conf.data.site("l_foot").xpos, start, atol=5e-4)
    assert abs(pin.compute_error(conf)[2]) < 1e-3  # heading kept


def test_slip_is_the_horizontal_distance_from_the_pin(humo20):
    """What a step left of a pin (a linearised step of a fast joint drifts millimetres)."""
    m = ik_model(humo20)
    conf = mink.Configuration(m, humo20.posture())
    pin = FootPinTask(m, "l_foot", "site")
    pin.target = pin.current(conf.data)
    assert pin.slip(conf.data) < 1e-12
    q = conf.q.copy()
    q[0] += 0.003   # the whole robot 3 mm forward, 4 mm left and 1 cm up: 5 mm of slip
    q[1] += 0.004
    q[2] += 0.01
    conf.update(q)
    assert pin.slip(conf.data) == pytest.approx(0.005, abs=1e-9)
