"""SupportLimit: a motion retargeted for playback keeps its CoM over the planted feet."""

import mink
import numpy as np

from humotion.geometry import convex_hull
from humotion.retarget.balance import SupportLimit
from humotion.retarget.ik import IkOptions
from humotion.retarget.retarget import Retargeter

from rt_helpers import J, motion_from, standing


def _lean(frames=60, fps=30.0, reach=0.45):
    """Feet planted, the whole upper body sliding forward by ``reach`` (m, human scale)."""
    p = standing(frames, fps)
    s = np.clip(np.linspace(-0.2, 1.2, frames), 0, 1)[:, None]
    upper = [J[n] for n in ("pelvis", "spine", "chest", "neck", "head", "l_shoulder", "l_elbow", "l_wrist",
                            "r_shoulder", "r_elbow", "r_wrist", "l_hip", "r_hip", "l_knee", "r_knee")]
    p[:, upper, 0] += reach * s
    return motion_from(p, fps)


def _com_margins(retargeter, result):
    solver = retargeter.solver
    lim = solver._support
    conf = mink.Configuration(solver.model)
    out = []
    for q in result.motion.qpos:
        conf.update(q)
        lim.feet = (0, 1)
        poly = lim.polygon(conf.data)
        c = conf.data.subtree_com[lim.root, :2]
        edges = np.roll(poly, -1, axis=0) - poly
        n = np.stack([edges[:, 1], -edges[:, 0]], 1) / np.linalg.norm(edges, axis=1, keepdims=True)
        out.append(float(((n * poly).sum(1) - n @ c).min()))
    return np.array(out)


def test_playback_keeps_the_com_over_the_feet(humo20):
    motion = _lean()
    servo = Retargeter(humo20)
    playback = Retargeter(humo20, IkOptions(playback=True))
    free = _com_margins(servo, servo(motion))
    held_result = playback(motion)
    held = _com_margins(playback, held_result)
    assert free.min() < 0.0  # following the human, the CoM leaves the feet
    assert held.min() > 0.010  # kept inside (margin 15 mm, approached at a fraction per step)
    assert held_result.metrics.foot_sliding_mean_mm_per_frame < 1.0


def test_rows_push_an_outside_com_back_in(humo20):
    retargeter = Retargeter(humo20)
    model = retargeter.solver.model
    corners = retargeter.solver._corners
    lim = SupportLimit(model, humo20.config.root_body, corners, margin=0.015, gain=0.5)
    conf = mink.Configuration(model, humo20.posture())
    assert lim.compute_qp_inequalities(conf, 1 / 30).G is None  # no foot planted: no rows
    lim.feet = (0, 1)
    c = lim.compute_qp_inequalities(conf, 1 / 30)
    assert len(c.h) == len(convex_hull(np.concatenate([conf.data.geom_xpos[k, :2] for k in corners])))
    assert (c.h > 0).all()  # standing: inside with room
    # Over the left foot only, the CoM (between the feet) is outside an edge: that row's bound is
    # negative, so the step must move the CoM back in.
    lim.feet = (0,)
    assert len(lim.polygon(conf.data)) >= 3
    c = lim.compute_qp_inequalities(conf, 1 / 30)
    assert (c.h < 0).any()
