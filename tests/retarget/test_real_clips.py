"""Real Bandai Namco and CMU clips onto humo20, the Menagerie OP3 and the G1 (skipped without ../shared)."""

import numpy as np
import pytest

from humotion.motion.canonical import to_canonical
from humotion.motion.io import load_motion
from humotion.retarget.retarget import Retargeter

from rt_helpers import shared_robot

CLIPS = (
    "data/bandai-namco-1/data/dataset-1_walk_active_001.bvh",
    "data/cmu/test/walking/walking_1.txt",
)


def _clip(shared, rel, frames):
    path = shared / rel
    if not path.exists():
        pytest.skip(f"{rel} not present")
    m = to_canonical(load_motion(path))
    return m.slice(0, min(frames, m.num_frames))


@pytest.fixture(scope="module", params=["humo20", "op3", "g1"])
def retargeter(request):
    if request.param == "humo20":
        from humotion.retarget.robots import load_robot

        return Retargeter(load_robot("humo20"))
    return Retargeter(shared_robot(request.param))


@pytest.mark.parametrize("rel", CLIPS)
def test_real_clip_meets_the_limits(shared, retargeter, rel):
    motion = _clip(shared, rel, 90 if rel.endswith(".bvh") else 240)
    res = retargeter(motion)
    m = res.metrics
    assert res.motion.qpos.shape == (motion.num_frames, retargeter.robot.model.nq)
    assert m.joint_limit_violations == 0
    assert m.velocity_limit_violations == 0
    assert m.self_collision_frames == 0
    assert m.floor_penetration_mm <= 2.0
    assert m.foot_sliding_mean_mm_per_frame <= 1.0
    assert m.contact_height_mean_mm <= 5.0
    assert m.hand_error_mean_mm <= 30.0
    assert res.targets.contacts.any()  # the walk has planted feet (CMU: after treadmill travel recovery)
    assert np.isfinite(res.motion.ik_residuals).all()


def test_a_side_step_keeps_the_hips_apart(shared):
    """humo20's and the OP3's hips met on side-steps and turns (27 and 21 frames, 6 mm deep, on
    the throughput benchmark's clips; the metric counts every pair, the IK avoided only the
    configured ones): their configs pair the two hip links now."""
    motion = to_canonical(load_motion(shared / "data/bandai-namco-1/data/dataset-1_walk-left_proud_001.bvh"))
    for robot in ("humo20", "op3"):
        res = Retargeter(shared_robot(robot))(motion)
        assert res.metrics.self_collision_frames == 0, (robot, res.metrics.self_collision_worst)
