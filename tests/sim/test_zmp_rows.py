"""The ZMP along a path as linear rows: the model against the check's own ZMP, and the rows."""

from dataclasses import replace

import numpy as np

from humotion.sim import scenarios
from humotion.sim.balance import analyse_balance
from humotion.sim.retime import _Path
from humotion.sim.settings import default_settings
from humotion.sim.zmp_rows import ZMP_SCALE, PathBalance, path_balance

FPS = 25.0


def _lean_path(sim, seconds=0.4):
    q = sim.model_qpos(scenarios.lean(sim, distance=0.04, seconds=seconds, fps=FPS))
    return np.vstack([q, np.repeat(q[-1:], 10, axis=0)])


def test_the_linear_zmp_is_the_checks_zmp_at_the_plans_own_timing(sim):
    """At path speed 1 (u = 0, x = 1) ``p0 + pb`` is the ZMP the check computes (unsmoothed)."""
    q = _lean_path(sim)
    path = _Path(sim.model, q, FPS)
    grid = path.knots
    bal = path_balance(sim, path.qpos_at(grid), path.spline(grid, 1), grid, 0.01)
    settings = default_settings()
    check = analyse_balance(sim, q, FPS, replace(settings, zmp_smoothing_s=0.0))
    inner = slice(3, -3)  # the ends differ by the one-sided differences
    err = np.linalg.norm((bal.p0 + bal.pb)[inner] - check.zmp[inner], axis=1)
    swing = np.linalg.norm(check.zmp[inner] - check.com[inner, :2], axis=1).max()
    assert swing > 0.03  # the lean moves the ZMP well away from the CoM
    assert err.max() < 0.2 * swing


def test_rows_bound_the_zmp_and_skip_a_static_lean():
    """One square support 0.2 m wide about the origin; the CoM at x = 0.05."""
    square = np.array([[1.0, 0], [0, 1], [-1, 0], [0, -1]])
    bal = PathBalance(p0=np.array([[0.05, 0.0], [0.09, 0.0]]), pa=np.array([[0.01, 0.0], [0.0, 0.0]]),
                      pb=np.array([[0.02, 0.0], [0.0, 0.0]]), normals=[square, square],
                      offsets=[np.full(4, 0.1), np.full(4, 0.1)])
    a, b, c, static = bal.rows(np.array([0.02, 0.02]))
    assert not static[0] and static[1]  # the second CoM is 1 cm inside, short of the 2 cm asked
    assert (a[1] == 0).all() and (b[1] == 0).all() and (c[1] == 0).all()
    # The front edge (+x): ZMP x = 0.05 + 0.01 u + 0.02 x must stay <= 0.1 - 0.02.
    for u, x, inside in ((0.0, 1.0, True), (0.0, 1.6, False), (1.0, 1.0, True), (2.0, 1.0, False)):
        row = a[0, 0] * u + b[0, 0] * x + c[0, 0]
        assert (row <= 1.0 + 1e-12) == inside
        np.testing.assert_allclose(row, 1.0 + (0.05 + 0.01 * u + 0.02 * x - 0.08) / ZMP_SCALE)
