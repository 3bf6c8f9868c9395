import json

import pytest

from humotion.sim import scenarios
from humotion.sim.check import check


def test_still_standing_passes(sim, standing):
    v = check(standing, sim)
    assert v.passed, v.reasons
    assert v.fell_at_s is None and v.first_failure_s is None
    assert v.min_margin_m > 0.03 and v.max_torque_ratio < 0.5


def test_slow_gesture_passes(sim):
    v = check(scenarios.gesture(sim, seconds=2.5), sim)
    assert v.passed, v.reasons


def test_com_led_outside_fails(sim, leaning):
    v = check(leaning, sim)
    assert not v.passed
    assert v.min_margin_m < 0
    assert v.fell_at_s is not None
    assert any(r.startswith("CoM outside") for r in v.reasons)
    assert v.first_failure_s <= v.fell_at_s


def test_foot_lifted_while_leaning_fails(sim):
    v = check(scenarios.lift_foot_leaning(sim, seconds=2.5), sim)
    assert not v.passed
    assert v.fell_at_s is not None


def test_json_has_the_verdict_fields(sim, leaning, tmp_path):
    v = check(leaning, sim)
    data = json.loads(v.save(tmp_path / "validation.json").read_text())
    for key in ("passed", "reasons", "min_margin_m", "max_torque_ratio", "fell_at_s", "tracking", "margins"):
        assert key in data
    assert data["passed"] is False
    assert len(data["margins"]["com_m"]) == leaning.num_frames
    assert set(data["tracking"]["joint_rms_rad"]) == set(sim.joint_names)


def test_wrong_joint_names_are_reported(sim, standing):
    from humotion.errors import InputError
    from humotion.motion.robot_motion import RobotMotion

    bad = RobotMotion(standing.qpos, standing.fps, ("nope",) + standing.joint_names[1:])
    with pytest.raises(InputError, match="nope"):
        check(bad, sim)


def test_a_joint_outside_its_range_fails_the_check(sim, standing):
    """What a servo would clamp is not what was checked: a plan outside a joint's range fails."""
    import numpy as np

    from humotion.motion.robot_motion import RobotMotion

    q = standing.joint_angles.copy()
    j = list(standing.joint_names).index("r_el")
    lo = sim.model.jnt_range[sim.model.joint("r_el").id, 0]
    q[5:9, j] = lo - 0.05
    qpos = np.concatenate([standing.qpos[:, :7], q], axis=1)
    v = check(RobotMotion(qpos, standing.fps, standing.joint_names, robot=standing.robot), sim, dynamic=False)
    assert not v.passed and any("r_el" in r and "outside its range" in r and "4 frames" in r for r in v.reasons)
    ok = check(standing, sim, dynamic=False)
    assert not any("outside its range" in r for r in ok.reasons)
