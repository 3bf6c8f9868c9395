"""SupportLimit: a motion retargeted for playback keeps its CoM over the planted feet."""

import mink
import numpy as np

from humotion.geometry import convex_hull
from humotion.retarget.balance import SupportLimit
from humotion.retarget.ik import IkOptions
from humotion.retarget.retarget import Retargeter

from rt_helpers import J, motion_from, shared_robot, standing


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


def test_centre_task_error_and_jacobian(humo20):
    """The CoM's offset from the centroid of the planted soles, and its Jacobian against a
    finite difference of the CoM."""
    import mujoco

    from humotion.retarget.balance import SupportCentreTask

    solver = Retargeter(humo20, IkOptions(playback=True)).solver
    lim = solver._support
    task = SupportCentreTask(lim, 1.0)
    conf = mink.Configuration(solver.model, solver.posture_q)
    np.testing.assert_array_equal(task.compute_error(conf), 0.0)  # no foot down: no pull
    task.feet = (0, 1)
    centre = np.concatenate([conf.data.geom_xpos[c, :2] for c in lim.corners]).mean(axis=0)
    np.testing.assert_allclose(task.compute_error(conf), conf.data.subtree_com[lim.root, :2] - centre)
    jac = task.compute_jacobian(conf)
    rng = np.random.default_rng(0)
    dq = rng.normal(size=solver.model.nv) * 1e-6
    dq[:6] = 0.0
    q1 = conf.q.copy()
    mujoco.mj_integratePos(solver.model, q1, dq, 1.0)
    before = conf.data.subtree_com[lim.root, :2].copy()
    after = mink.Configuration(solver.model, q1).data.subtree_com[lim.root, :2]
    np.testing.assert_allclose(after - before, jac @ dq, atol=1e-9)


def test_a_key_out_of_reach_does_not_lean_the_body_off_its_feet():
    """A hand raised past the G1's reach: without the CoM centring (key solves and tracking) the
    trunk leans back (the CoM moves toward the heels); with it the CoM stays near the middle."""
    g1 = shared_robot("g1")
    fps = 25.0
    p = standing(50, fps)
    u = np.clip(np.linspace(0, 1.4, 50), 0, 1)[:, None]
    p[:, J["l_wrist"]] = p[0, J["l_wrist"]] + u * (np.array([0.05, 0.3, 2.1]) - p[0, J["l_wrist"]])
    p[:, J["l_elbow"]] = p[0, J["l_elbow"]] + u * (np.array([0.02, 0.25, 1.8]) - p[0, J["l_elbow"]])
    motion = motion_from(p, fps)
    margins = {}
    for w in (0.0, 4.0):
        rt = Retargeter(g1, IkOptions(playback=True, path_only=True, balance_weight=w, com_path_weight=3 * w))
        margins[w] = _com_margins(rt, rt(motion, np.array([0, 49])))
    assert margins[4.0].min() > margins[0.0].min() + 0.02
    assert margins[4.0].min() > 0.04


def _polygons(robot):
    """(IK support polygon, the check's support polygon) of ``robot`` at its standing reference."""
    import mujoco

    from humotion.retarget.ik import IkSolver
    from humotion.sim.scene import build_sim_robot
    from humotion.sim.settings import default_settings
    from humotion.sim.support import FootPoints

    ik = IkSolver(robot, IkOptions(playback=True, path_only=True))
    conf = mink.Configuration(ik.model)
    conf.update(robot.reference_qpos)
    ik._support.feet = (0, 1)
    sim = build_sim_robot(robot)
    d = mujoco.MjData(sim.model)
    d.qpos[:] = robot.reference_qpos
    mujoco.mj_kinematics(sim.model, d)
    floor = FootPoints(sim).world(d)[:, 2].min()
    return ik._support.polygon(conf.data), FootPoints(sim).support(d, default_settings().contact_height_m, floor).polygon


def _extent(poly):
    return np.concatenate([poly.min(axis=0), poly.max(axis=0)])


def test_the_support_polygon_is_the_checks_on_box_feet(humo20):
    ik_poly, check_poly = _polygons(humo20)
    np.testing.assert_allclose(_extent(ik_poly), _extent(check_poly), atol=2e-3)


def test_the_support_polygon_of_sphere_feet_is_where_the_spheres_touch():
    """The G1's soles are rows of spheres: they stand on the spheres' lowest points, not on their
    bounding box (10 mm larger all round, which let the CoM sit at the real heel edge)."""
    g1 = shared_robot("g1")
    ik_poly, check_poly = _polygons(g1)
    np.testing.assert_allclose(_extent(ik_poly), _extent(check_poly), atol=2e-3)


def test_the_tracking_keeps_the_com_near_the_key_poses_while_the_arms_come_down():
    """Both arms up, down, up, down on the G1: its elbow stops at its limit while the arms come
    down, and the tracking used to lean the whole body back for the hands until the CoM sat at
    the heel edge (4 mm inside; the G1 tipped over in physics). Pulled along the key solutions'
    CoM, it stays well inside."""
    from humotion.motion.canonical import CANONICAL
    from humotion.motion.interpolate import interpolate_missing
    from humotion.motion.motion import Motion
    from humotion.motion.poses import pose
    from humotion.sim.balance import analyse_balance
    from humotion.sim.scene import build_sim_robot

    g1 = shared_robot("g1")
    keys = {0: "stand", 30: "arms-up", 55: "stand", 85: "arms-up", 125: "stand"}
    pos = np.zeros((126, 21, 3), np.float32)
    mask = np.zeros((126, 21), bool)
    for t, name in keys.items():
        pos[t], mask[t] = pose(name), True
    human = interpolate_missing(Motion(pos, 25.0, CANONICAL, mask=mask))
    frames = np.array(sorted(keys))
    result = Retargeter(g1, IkOptions(playback=True, path_only=True))(human, frames, given=mask)
    margins = analyse_balance(build_sim_robot(g1), result.motion.qpos, 25.0).com_margin
    assert margins.min() > 0.04
