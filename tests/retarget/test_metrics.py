"""Each quality metric on hand-made robot trajectories with a known answer."""

import numpy as np
import pytest

from humotion.retarget.metrics import MetricsEvaluator
from humotion.retarget.targets import build_targets

from rt_helpers import standing


@pytest.fixture(scope="module")
def setup(humo20_retargeter):
    r = humo20_retargeter
    p = standing(20)
    targets = build_targets(p, np.ones(p.shape[:2], bool), 30.0, r.robot)
    q, pinned = r.solver.solve(targets, 30.0)
    return r, targets, q, pinned


def _evaluate(r, q, targets, pinned=None):
    return MetricsEvaluator(r.robot, r.solver.model).evaluate(q, 30.0, targets, pinned)[0]


def _adr(r, joint):
    return r.solver.model.joint(joint).qposadr[0]


def test_clean_standing_motion_has_no_violations(setup):
    r, targets, q, pinned = setup
    m = _evaluate(r, q, targets, pinned)
    assert m.joint_limit_violations == m.velocity_limit_violations == m.self_collision_frames == 0
    assert m.foot_sliding_max_mm_per_frame < 0.1 and m.floor_penetration_mm < 0.1
    assert m.jitter_rad_s2 < 0.01


def test_joint_limit_violations_are_counted(setup):
    r, targets, q, pinned = setup
    bad = q.copy()
    hi = r.robot.joint_range("l_knee")[1]
    bad[5:8, _adr(r, "l_knee")] = hi + 0.1  # 3 frames beyond the range
    assert _evaluate(r, bad, targets, pinned).joint_limit_violations == 3


def test_velocity_violations_are_counted(setup):
    r, targets, q, pinned = setup
    bad = q.copy()
    bad[10:, _adr(r, "head_pan")] += 0.3  # one 9 rad/s step (limit 4.8)
    m = _evaluate(r, bad, targets, pinned)
    assert m.velocity_limit_violations == 1
    assert m.max_velocity_ratio == pytest.approx(0.3 * 30 / 4.8, rel=1e-3)
    assert m.jitter_rad_s2 > 0


def test_self_collision_frames_are_counted(setup):
    r, targets, q, pinned = setup
    bad = q.copy()
    bad[4:9, _adr(r, "l_hip_roll")] = 0.35   # both legs fully adducted: the thighs overlap
    bad[4:9, _adr(r, "r_hip_roll")] = -0.35
    bad[4:9, _adr(r, "l_hip_yaw")] = 0.0
    m = _evaluate(r, bad, targets, pinned)
    assert m.self_collision_frames == 5 and m.min_self_distance_mm < 0


def test_sliding_and_penetration_are_measured(setup):
    r, targets, q, pinned = setup
    slid = q.copy()
    slid[:, 0] += 0.002 * np.arange(len(q))  # the whole robot drifts 2 mm per frame
    m = _evaluate(r, slid, targets, np.ones((len(q), 2), bool))
    assert m.foot_sliding_mean_mm_per_frame == pytest.approx(2.0, abs=0.05)
    sunk = q.copy()
    sunk[:, 2] -= 0.010
    assert _evaluate(r, sunk, targets, pinned).floor_penetration_mm == pytest.approx(10.0 - 1.0, abs=0.6)


# -- nothing to measure is null with a reason, never 0 --------------------------------------

def test_no_foot_held_is_not_measured_not_zero(setup):
    """The robot's foot is never held: sliding and contact height have nothing to measure."""
    from humotion.retarget.metrics import format_metric

    r, targets, q, _ = setup
    m = _evaluate(r, q, targets, np.zeros((len(q), 2), bool))
    assert m.contact_coverage == 0.0 and m.contact_frames == 0  # measured: the human's feet are down
    for key in ("foot_sliding_mean_mm_per_frame", "foot_sliding_max_mm_per_frame", "contact_height_mean_mm",
                "contact_height_max_mm", "sole_height_mean_mm"):
        assert getattr(m, key) is None
        assert m.not_measured[key] == "no foot held: contact coverage 0.00"
    d = m.to_dict()
    assert d["foot_sliding_mean_mm_per_frame"] is None
    assert format_metric(d, "foot_sliding_mean_mm_per_frame", ".2f", "mm/frame") == \
        "not measured (no foot held: contact coverage 0.00)"
    assert format_metric(d, "hand_error_mean_mm", ".1f", "mm").endswith(" mm")


def test_human_without_foot_contact_has_no_coverage(setup):
    import dataclasses

    r, targets, q, pinned = setup
    airborne = dataclasses.replace(targets, contacts=np.zeros_like(targets.contacts))
    m = _evaluate(r, q, airborne, np.zeros_like(pinned))
    assert m.contact_coverage is None  # was 1.0: "all held" of nothing
    assert m.not_measured["contact_coverage"] == "the human's feet never touch the floor"
    assert m.foot_sliding_mean_mm_per_frame is None


def test_one_frame_has_no_speed_or_jitter(setup):
    r, targets, q, pinned = setup
    one = targets.__class__(frames=[f.__class__(**{**f.__dict__, "pose": f.pose[:1]}) for f in targets.frames],
                            contacts=targets.contacts[:1], scale_info=targets.scale_info, human=targets.human[:1])
    m = _evaluate(r, q[:1], one, pinned[:1])
    assert m.velocity_limit_violations is None and m.max_velocity_ratio is None and m.jitter_rad_s2 is None
    assert m.not_measured["max_velocity_ratio"] == "one frame: no joint speed"
    assert m.joint_limit_violations == 0 and m.keypoint_error_mean_mm is not None


# -- self-collision over every pair that can collide ------------------------------------------

@pytest.fixture(scope="module")
def unconfigured(humo20):
    """humo20 with no collision_pairs in its config: the IK avoids nothing, the check counts all."""
    import dataclasses

    from humotion.retarget.limits import ik_model
    from humotion.retarget.robots import load_robot

    robot = load_robot("humo20", dataclasses.replace(humo20.config, collision_pairs=[]))
    return robot, ik_model(robot)


def test_self_collision_counts_pairs_not_configured(setup, unconfigured):
    r, targets, q, pinned = setup
    robot, model = unconfigured
    bad = q.copy()
    bad[4:9, _adr(r, "l_hip_roll")] = 0.35  # the thighs overlap: no configured pair watches them
    bad[4:9, _adr(r, "r_hip_roll")] = -0.35
    bad[4:9, _adr(r, "l_hip_yaw")] = 0.0
    m = MetricsEvaluator(robot, model).evaluate(bad, 30.0, targets, pinned)[0]
    assert m.self_collision_frames == 5
    worst = m.self_collision_worst[0]
    assert worst["frames"] == 5 and worst["depth_mm"] > 0
    assert all(n.startswith(("l_", "r_")) for n in worst["geoms"])
    assert {n[0] for n in worst["geoms"]} == {"l", "r"}  # left leg against right leg
    assert m.min_self_distance_mm is None
    assert m.not_measured["min_self_distance_mm"] == "no collision_pairs configured"
    clean = MetricsEvaluator(robot, model).evaluate(q, 30.0, targets, pinned)[0]
    assert clean.self_collision_frames == 0 and clean.self_collision_worst == []


PAIRS_XML = """
<mujoco>
  <worldbody>
    <body name="root">
      <freejoint/>
      <geom name="root_box" type="box" size="0.1 0.1 0.1"/>
      <body name="child" pos="0 0 0.15">
        <joint name="j1" axis="0 1 0"/>
        <geom name="child_box" type="box" size="0.05 0.05 0.1"/>
        <body name="welded" pos="0 0 0.2">
          <geom name="welded_box" type="box" size="0.05 0.05 0.05"/>
          <body name="tip" pos="0 0 0.1">
            <joint name="j2" axis="0 1 0"/>
            <geom name="tip_ball" type="sphere" size="0.03" pos="0 0 0.1"/>
            <geom name="tip_ghost" type="sphere" size="0.03" pos="0 0 0.1" contype="2" conaffinity="2"/>
          </body>
        </body>
      </body>
      <body name="arm" pos="0.2 0 0.45">
        <joint name="j3" axis="0 1 0"/>
        <geom name="arm_touching" type="sphere" size="0.06" pos="-0.13 0 -0.05"/>
        <geom name="arm_far" type="sphere" size="0.02" pos="0.1 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_collidable_pairs_follow_the_geometry():
    """Compatible contype/conaffinity, not the same rigid piece or parent and child (welded
    bodies count as one), and not already touching at the rest pose."""
    import mujoco

    from humotion.retarget.metrics import collidable_pairs

    m = mujoco.MjModel.from_xml_string(PAIRS_XML)
    names = lambda p: {frozenset((m.geom(a).name, m.geom(b).name)) for a, b in p}  # noqa: E731
    got = names(collidable_pairs(m, range(m.ngeom), m.qpos0))
    # the arm's big ball touches the welded box at rest: left out; its far ball is not
    assert frozenset(("arm_touching", "welded_box")) not in got
    assert frozenset(("arm_far", "welded_box")) in got
    assert frozenset(("child_box", "welded_box")) not in got   # welded: one rigid piece
    assert frozenset(("root_box", "child_box")) not in got     # parent and child
    assert frozenset(("child_box", "tip_ball")) not in got     # parent (through the weld) and child
    assert frozenset(("tip_ball", "welded_box")) not in got    # parent and child
    assert frozenset(("root_box", "tip_ball")) in got          # two joints apart
    assert not any("tip_ghost" in p for p in got)              # contype 2 meets nothing


def test_a_pair_the_mjcf_excludes_is_not_counted():
    """MuJoCo signs an excluded body pair (body1 << 16) + body2; read with +1 offsets, no
    exclusion ever matched, and the all-pairs metric counted pairs the physics never collides."""
    import mujoco

    from test_frames import humanoid_xml

    from humotion.retarget.metrics import collidable_pairs

    base = humanoid_xml()
    excluded = base.replace("</worldbody>", '</worldbody><contact><exclude body1="lradius" body2="rradius"/></contact>')

    def body_pairs(xml):
        m = mujoco.MjModel.from_xml_string(xml)
        return {frozenset((m.body(int(m.geom_bodyid[a])).name, m.body(int(m.geom_bodyid[b])).name))
                for a, b in collidable_pairs(m, range(m.ngeom), None)}

    pair = frozenset(("lradius", "rradius"))
    assert pair in body_pairs(base) and pair not in body_pairs(excluded)
