import numpy as np

from humotion.sim.balance import analyse_balance, zmp_from_com


def test_zmp_of_a_still_com_is_its_projection():
    com = np.tile([0.1, -0.02, 0.3], (30, 1))
    zmp = zmp_from_com(com, np.zeros((30, 3)), mass=3.0, fps=30.0)
    assert np.allclose(zmp, com[:, :2])


def test_zmp_leads_an_accelerating_com_backwards():
    fps, a, z = 100.0, 2.0, 0.25
    t = np.arange(100) / fps
    com = np.stack([0.5 * a * t ** 2, np.zeros_like(t), np.full_like(t, z)], 1)
    zmp = zmp_from_com(com, np.zeros_like(com), mass=3.0, fps=fps)
    # x_zmp = x - z * a / g in the interior
    assert np.allclose(zmp[5:-5, 0], com[5:-5, 0] - z * a / 9.81, atol=1e-6)


def test_standing_has_positive_margins(sim, standing):
    b = analyse_balance(sim, sim.model_qpos(standing), standing.fps)
    assert (b.com_margin > 0.03).all() and (b.zmp_margin > 0.03).all()
    assert all(s.feet == ("left", "right") for s in b.supports)


def test_leaning_com_leaves_the_polygon(sim, leaning):
    b = analyse_balance(sim, sim.model_qpos(leaning), leaning.fps)
    assert b.com_margin[0] > 0.03
    assert b.com_margin.min() < -0.005
    assert b.com[-1, 0] > b.com[0, 0] + 0.07
