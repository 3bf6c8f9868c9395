import mujoco
import numpy as np

from humotion.sim.scenarios import standing_qpos
from humotion.sim.support import FootPoints, convex_hull, shrink_target, signed_margin

SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)


def test_convex_hull_is_ccw_and_drops_inner_points():
    hull = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0]]))
    assert len(hull) == 4
    area = 0.5 * np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area > 0  # counter-clockwise


def test_signed_margin_inside_outside_and_degenerate():
    assert np.isclose(signed_margin([0.5, 0.5], SQUARE), 0.5)
    assert np.isclose(signed_margin([0.9, 0.5], SQUARE), 0.1)
    assert np.isclose(signed_margin([2.0, 0.5], SQUARE), -1.0)
    assert np.isclose(signed_margin([2.0, 2.0], SQUARE), -np.sqrt(2))
    assert np.isclose(signed_margin([0.5, 1.0], np.array([[0, 0], [1, 0]])), -1.0)  # a line
    assert signed_margin([0, 0], np.zeros((0, 2))) == -np.inf


def test_shrink_target_moves_outside_points_inside_by_the_inset():
    p = shrink_target([2.0, 0.5], SQUARE, 0.1)
    assert np.isclose(signed_margin(p, SQUARE), 0.1, atol=1e-6)
    assert np.allclose(shrink_target([0.5, 0.5], SQUARE, 0.1), [0.5, 0.5])


def test_standing_robot_has_both_feet_down_and_com_inside(sim):
    d = mujoco.MjData(sim.model)
    d.qpos[:] = standing_qpos(sim)
    mujoco.mj_kinematics(sim.model, d)
    mujoco.mj_comPos(sim.model, d)
    support = FootPoints(sim).support(d, 0.005)
    assert support.feet == ("left", "right")
    assert np.allclose(support.lowest, 0.0, atol=1e-6)
    assert signed_margin(d.subtree_com[0, :2], support.polygon) > 0.03
    # Raise the robot 2 cm: nothing on the floor.
    d.qpos[2] += 0.02
    mujoco.mj_kinematics(sim.model, d)
    assert FootPoints(sim).support(d, 0.005).feet == ()
