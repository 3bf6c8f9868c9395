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


@pytest.fixture(scope="module")
def unservoed():
    """humo20 with its knee servos taken out (the rest keep their force limits), and with none."""
    from test_dynamics import humo20_without_servos

    return humo20_without_servos(lambda joint: joint.endswith("knee")), humo20_without_servos(lambda joint: True)


def test_torque_compared_with_nothing_is_null_with_a_reason(standing, unservoed, tmp_path):
    knees_out, none = unservoed
    v = check(standing, knees_out, dynamic=False)
    assert v.torque_ratio_per_joint["l_knee"] is None and v.torque_limit_per_joint["l_knee"] is None
    assert v.not_measured["torque_ratio_per_joint.l_knee"] == "not compared: no actuator drives it"
    assert v.torque_limit_per_joint["l_hip_pitch"] == pytest.approx(4.1)
    assert v.torque_ratio_per_joint["l_hip_pitch"] > 0 and v.max_torque_ratio > 0
    v = check(standing, none, dynamic=False)
    assert v.max_torque_ratio is None  # was 0.0: "well within the limits" of nothing
    assert v.not_measured["max_torque_ratio"] == "no joint's torque compared: no actuator drives it"
    data = json.loads(v.save(tmp_path / "validation.json").read_text())
    assert data["max_torque_ratio"] is None and "max_torque_ratio" in data["not_measured"]


def test_no_playback_is_not_read_as_did_not_fall(sim, standing):
    v = check(standing, sim, dynamic=False)
    assert v.fell_at_s is None and v.not_measured["fell_at_s"] == "physics playback not run (dynamic=False)"
    assert "fell_at_s" not in check(standing, sim).not_measured
