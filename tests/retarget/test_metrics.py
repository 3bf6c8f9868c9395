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
