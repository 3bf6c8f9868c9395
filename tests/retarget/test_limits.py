"""CollisionLimit, JointBoxLimit and the IK model: the displacement bound, push-out, the floor
and sole corners, and the merged range / speed rows."""

import mink
import mujoco
import numpy as np
import pytest

from humotion.retarget.ik import SOLVER
from humotion.retarget.limits import (
    FLOOR_GEOM,
    SOLE_CORNER,
    CollisionLimit,
    JointBoxLimit,
    ik_model,
)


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


def test_rows_kept_for_a_pose_are_the_rows_of_that_pose(model, humo20):
    """The rows are kept for the pose (and skip / relaxed) they were taken at, so a frame
    re-solved in sub-steps from the same pose does not measure its pairs again; another pose,
    another skip or relaxed gets its own, as a fresh limit computes them."""
    lim = _thighs_limit(model, margin=0.05)
    q = humo20.posture()
    conf = mink.Configuration(model, q)
    first = lim.compute_qp_inequalities(conf, 1 / 30)
    assert lim.compute_qp_inequalities(conf, 1 / 120) is first
    q[model.joint("l_hip_roll").qposadr[0]] = 0.3
    q[model.joint("r_hip_roll").qposadr[0]] = -0.3
    conf.update(q)
    moved = lim.compute_qp_inequalities(conf, 1 / 30)
    fresh = _thighs_limit(model, margin=0.05).compute_qp_inequalities(conf, 1 / 30)
    np.testing.assert_array_equal(moved.G, fresh.G)
    np.testing.assert_array_equal(moved.h, fresh.h)
    assert moved.h[0] < 0
    lim.relaxed = True
    assert lim.compute_qp_inequalities(conf, 1 / 30).h[0] == 0.0  # relaxed: hold, not push out
    lim.relaxed = False
    lim.skip = np.ones_like(lim.skip)
    assert lim.compute_qp_inequalities(conf, 1 / 30).G is None and lim.last_active == []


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


def test_joint_box_limit_solves_like_minks_three_limits(model, humo20):
    """Same QP solution as ConfigurationLimit + VelocityLimit + FreeJointVelocityLimit, with
    fewer rows, for poses near and at the joint ranges and targets that drive into them."""
    speeds = humo20.velocity_limits()
    box = JointBoxLimit(model, speeds, base_linear=0.5, base_angular=2.0)
    mink_limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, speeds),
                   mink.FreeJointVelocityLimit(model, max_linear_velocity=0.5, max_angular_velocity=2.0)]
    rng = np.random.default_rng(0)
    lo, hi = model.jnt_range[1:, 0], model.jnt_range[1:, 1]
    task = mink.PostureTask(model, cost=1.0)
    hits = 0
    for _ in range(30):
        q = humo20.posture().copy()
        q[7:] = np.clip(q[7:] + rng.normal(size=model.nq - 7), lo, hi)  # some joints at their range
        conf = mink.Configuration(model, q)
        target = q.copy()
        target[:3] += rng.normal(size=3)
        target[7:] += rng.normal(size=model.nq - 7) * 2.0
        task.set_target(target)
        a = mink.solve_ik(conf, [task], 1 / 30, SOLVER, damping=1e-6, limits=mink_limits)
        b = mink.solve_ik(conf, [task], 1 / 30, SOLVER, damping=1e-6, limits=[box])
        np.testing.assert_allclose(b, a, atol=1e-6)
        hits += int(np.isclose(np.abs(a[6:]), np.array([speeds[n] for n in humo20.joint_names])).any())
    assert hits > 20  # the speed bound was active, not just the ranges
    rows = sum(len(lim.compute_qp_inequalities(conf, 1 / 30).h) for lim in mink_limits)
    assert len(box.compute_qp_inequalities(conf, 1 / 30).h) < 0.6 * rows


def test_joint_box_limit_keeps_a_limited_ball_joints_angle_row():
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><compiler angle="radian"/><worldbody><body><joint type="ball" range="0 1" limited="true"/>'
        '<geom size="0.1"/><body pos="0 0 0.3"><joint name="h" type="hinge" range="-1 1"/><geom size="0.1"/></body>'
        "</body></worldbody></mujoco>")
    conf = mink.Configuration(m)
    q = conf.q.copy()
    q[:4] = [np.cos(0.4), np.sin(0.4), 0, 0]  # ball turned 0.8 rad (limit 1)
    conf.update(q)
    box = JointBoxLimit(m, {"h": 2.0})
    ref = mink.ConfigurationLimit(m).compute_qp_inequalities(conf, 0.1)
    c = box.compute_qp_inequalities(conf, 0.1)
    np.testing.assert_allclose(c.G[-1], ref.G[-1])
    np.testing.assert_allclose(c.h[-1], ref.h[-1])
    assert c.h[-1] == pytest.approx(0.95 * 0.2, abs=1e-9)  # gain * (1 - 0.8)


def test_a_sole_corner_exactly_on_the_floor_is_held_up_not_sideways(model, humo20):
    """At zero distance mj_geomDistance gives no from-to direction: the floor's normal is used."""
    corners = [g for g in range(model.ngeom) if model.geom(g).name.startswith(SOLE_CORNER)]
    lim = CollisionLimit(model, [([(corners, [FLOOR_GEOM])], 0.0, 0.02, 0.85)])
    conf = mink.Configuration(model, humo20.posture())
    corner = corners[0]
    q = conf.q.copy()
    q[2] -= conf.data.geom_xpos[corner, 2] - model.geom_size[corner, 0]  # that corner at z = 0 exactly
    conf.update(q)
    c = lim.compute_qp_inequalities(conf, 1 / 30)
    row = c.G[lim.last_active.index(next(i for i in lim.last_active if corner in lim.geom_id_pairs[i]))]
    jac = np.zeros((3, model.nv))
    p = conf.data.geom_xpos[corner] - [0, 0, model.geom_size[corner, 0]]
    mujoco.mj_jac(model, conf.data, jac, None, p, model.geom_bodyid[corner])
    np.testing.assert_allclose(row, -jac[2], atol=1e-9)  # -dz <= 0: the corner may not go down


def test_acceleration_bound_follows_the_previous_step_and_yields_to_the_range(model, humo20):
    accel = {j: 20.0 for j in humo20.joint_names}
    box = JointBoxLimit(model, humo20.velocity_limits(), accelerations=accel)
    conf = mink.Configuration(model, humo20.posture())
    dt = 1 / 30
    dof = model.joint("l_sho_pitch").dofadr[0]
    box.previous = np.zeros(model.nv)
    box.previous[dof] = 0.1  # last step: 0.1 rad (3 rad/s)
    c = box.compute_qp_inequalities(conf, dt)
    up = c.h[np.flatnonzero(c.G[:, dof] == 1.0)][0]
    low = c.h[np.flatnonzero(c.G[:, dof] == -1.0)][0]
    assert up == pytest.approx(0.1 + 20.0 * dt**2) and -low == pytest.approx(0.1 - 20.0 * dt**2)
    # At the range's end, still moving towards it: the range wins over the acceleration bound.
    q = conf.q.copy()
    q[model.joint("l_sho_pitch").qposadr[0]] = model.jnt_range[model.joint("l_sho_pitch").id, 1]
    conf.update(q)
    c = box.compute_qp_inequalities(conf, dt)
    up = c.h[np.flatnonzero(c.G[:, dof] == 1.0)][0]
    low = c.h[np.flatnonzero(c.G[:, dof] == -1.0)][0]
    assert up <= 1e-9 and -low <= up  # a non-empty box that never leaves the range


def _proposed_standing(tmp_path, **shape):
    """A test humanoid (``test_frames.humanoid_xml(**shape)``) on its proposed config: the robot,
    its IK model and data, its own model and data, both in the standing reference pose."""
    from test_frames import humanoid_xml

    from humotion.retarget.propose import propose_config
    from humotion.retarget.robots import load_robot

    xml, cfg = tmp_path / "bot.xml", tmp_path / "bot.yaml"
    xml.write_text(humanoid_xml(**shape))
    cfg.write_text(propose_config(xml))
    robot = load_robot(xml, cfg)
    m, rm = ik_model(robot), robot.model
    d, rd = mujoco.MjData(m), mujoco.MjData(rm)
    d.qpos[:] = rd.qpos[:] = robot.reference_qpos
    mujoco.mj_kinematics(m, d)
    mujoco.mj_kinematics(rm, rd)
    return robot, m, d, rm, rd


@pytest.mark.parametrize("axes", ["yup", "xup"])
def test_sole_corners_lie_on_the_sole_of_a_model_whose_body_z_is_not_up(tmp_path, axes):
    """A y-up model with identity body frames has its foot bodies' z forward: corners across
    body z lay on the foot's back face, a foot never read as down, and a walk held its feet in
    0.16 of the human's contact frames (0.95 for the same model built z-up). The corners are on
    the face the foot stands on in the reference pose; the walk's feet are held."""
    from humotion.retarget.retarget import Retargeter
    from humotion.retarget.robots import collision_geoms
    from humotion.retarget.verify import load_verify_clips

    robot, m, d, rm, rd = _proposed_standing(tmp_path, axes=axes)
    for foot in robot.config.feet:
        corners = np.array([d.geom_xpos[g] for g in range(m.ngeom) if m.geom(g).name.startswith(f"{SOLE_CORNER}{foot.side}_")])
        (box,) = collision_geoms(rm, foot.geoms[0])
        low = rd.geom_xpos[box][2] - np.abs(rd.geom_xmat[box].reshape(3, 3)[2]) @ rm.geom_size[box]
        assert len(corners) == 4 and np.allclose(corners[:, 2], low, atol=1e-6)
        assert np.ptp(corners[:, 0]) > 0.15 and np.ptp(corners[:, 1]) > 0.05  # the sole, 0.2 x 0.08 m
    (walk,) = load_verify_clips(("walk",))
    assert Retargeter(robot)(walk).metrics.contact_coverage >= 0.8


def test_sole_corners_hold_a_pitched_capsule_by_its_surface_not_its_turned_box(tmp_path):
    """A capsule heel pitched in its body (dm_control's CMU feet): its bounding box turned into the
    sole's axes reaches below the capsule, corners the IK then holds on the floor with the real
    heel above it (dm_control's humanoid walk held its feet in 0.73 of the contact frames, 0.95
    with the corners on the surface). The lowest corner is the capsule's own lowest point."""
    from humotion.retarget.frames import bottom_points
    from humotion.retarget.robots import collision_geoms

    robot, m, d, rm, rd = _proposed_standing(tmp_path, feet="tilted")
    for foot in robot.config.feet:
        geoms = [g for n in foot.geoms for g in collision_geoms(rm, n)]
        assert any(int(rm.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_CAPSULE) for g in geoms)
        low = min(bottom_points(rm, rd, g, np.array([0, 0, 1.0]))[:, 2].min() for g in geoms)
        corners = [d.geom_xpos[g][2] for g in range(m.ngeom) if m.geom(g).name.startswith(f"{SOLE_CORNER}{foot.side}_")]
        assert np.allclose(corners, low, atol=1e-6)


def test_a_pair_close_at_rest_keeps_half_its_rest_clearance_not_the_whole_margin():
    """Two spheres 22 mm apart at rest under a 20 mm margin: the margin would pin them where they
    stand (the G1's upper arm beside its torso, which then could not swing in for a clap); they
    keep 11 mm. A pair far apart at rest keeps the whole margin."""
    model = mujoco.MjModel.from_xml_string("""
<mujoco><worldbody>
  <body name="a"><joint name="ax" type="slide" axis="1 0 0"/><geom name="a" type="sphere" size="0.05" pos="0 0 1"/></body>
  <body name="b"><joint name="bx" type="slide" axis="1 0 0"/><geom name="b" type="sphere" size="0.05" pos="0.122 0 1"/></body>
  <body name="c"><joint name="cx" type="slide" axis="1 0 0"/><geom name="c" type="sphere" size="0.05" pos="0 1 1"/></body>
</worldbody></mujoco>""")
    groups = [([(["a"], ["b"]), (["a"], ["c"])], 0.02, 0.1, 0.5)]
    lim = CollisionLimit(model, groups, rest=np.zeros(model.nq))
    margins = dict(zip(map(tuple, lim.geom_id_pairs), lim.pair_min_distance))
    a, b, c = (model.geom(n).id for n in "abc")
    assert margins[(a, b)] == pytest.approx(0.011, abs=1e-6)
    assert margins[(a, c)] == pytest.approx(0.02)
    assert CollisionLimit(model, groups).pair_min_distance.tolist() == [0.02, 0.02]  # without a rest pose
