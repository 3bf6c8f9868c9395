"""Fidelity: hand-computed limb directions, the three verdicts, and a plan that misses a key is
never passed."""

import numpy as np
import pytest

from humotion.motion.canonical import CANONICAL
from humotion.motion.motion import Motion
from humotion.motion.robot_motion import RobotMotion
from humotion.pipeline.keyframes import load_keyframes
from humotion.pipeline.plan_file import Plan
from humotion.pipeline.bundled import KEYFRAMES_DIR
from humotion.retarget.ik import IkSolver
from humotion.retarget.keyposes import KeyPoseSolver, key_frames_of
from humotion.retarget.robots import load_robot
from humotion.retarget.targets import build_targets
from humotion.sim.fidelity import (PASSED, UNFAITHFUL, UNSAFE, limb_directions, measure_fidelity,
                                   robot_frame_for_time, verdict)
from humotion.motion.interpolate import interpolate_missing
from humotion.motion.canonical import CANONICAL_INDEX as J


def test_limb_direction_is_the_angle_between_the_vectors():
    human = np.zeros((21, 3))
    human[J["r_shoulder"]] = [0, -0.2, 1.4]
    human[J["r_wrist"]] = [0, -0.2, 0.9]  # arm hanging down
    robot = {"r_shoulder": np.array([0, -0.1, 0.3]), "r_wrist": np.array([0.15, -0.1, 0.3])}  # arm forward
    assert limb_directions(robot, human, ["right arm"])["right arm"] == pytest.approx(90.0)
    robot["r_wrist"] = np.array([0.0, -0.1, 0.1])
    assert limb_directions(robot, human, ["right arm"])["right arm"] == pytest.approx(0.0, abs=1e-6)


def test_three_verdicts():
    assert verdict(True, {"faithful": True}) == PASSED
    assert verdict(True, {"faithful": False}) == UNFAITHFUL
    assert verdict(False, {"faithful": True}) == UNSAFE
    assert verdict(False, {"faithful": False}) == UNSAFE
    assert verdict(True, {"faithful": None}) == PASSED  # nothing to judge: safety alone


def test_retimed_plan_maps_keys_through_source_times():
    rm = RobotMotion(np.zeros((5, 7 + 20)), 10.0, tuple(f"j{i}" for i in range(20)),
                     meta={"source_time_s": [0.0, 0.05, 0.1, 0.2, 0.4]})
    assert robot_frame_for_time(rm, 0.2) == 3
    assert robot_frame_for_time(RobotMotion(rm.qpos, 10.0, rm.joint_names), 0.2) == 2


@pytest.fixture(scope="module")
def wave():
    robot = load_robot("humo20")
    kf = load_keyframes(KEYFRAMES_DIR / "wave.yaml")
    partial = kf.to_partial_motion()
    human = interpolate_missing(partial)
    targets = build_targets(human.positions, human.mask, human.fps, robot)
    frames = key_frames_of(partial.mask)
    keys = KeyPoseSolver(IkSolver(robot)).solve(targets, frames, human=targets.human)
    return robot, kf, partial, human, targets, frames, keys


def _motion(robot, qpos, fps):
    return RobotMotion(qpos, fps, robot.joint_names, robot=robot.name)


def test_a_plan_through_the_key_poses_is_faithful(wave):
    robot, kf, partial, human, targets, frames, keys = wave
    T = human.num_frames
    idx = np.clip(np.searchsorted(frames, np.arange(T), side="right") - 1, 0, len(frames) - 1)
    qpos = keys.qpos[idx]  # jumps from key to key: every key met exactly
    f = measure_fidelity(robot, _motion(robot, qpos, human.fps), human, partial.mask, keys.qpos, kf.duration,
                         targets=targets)
    assert all(not k.failures for k in f.keys)
    assert f.final_joint_error_rad == pytest.approx(0.0, abs=1e-9)
    assert f.worst_hand_error_m < 0.03 and f.worst_direction_deg < 15
    assert f.stretch == pytest.approx(T / human.fps / kf.duration)


def test_a_robot_that_never_waves_is_unfaithful_and_the_plan_never_passed(wave):
    robot, kf, partial, human, targets, frames, keys = wave
    stand = np.repeat(keys.qpos[:1], human.num_frames, axis=0)  # holds the first key (stand) throughout
    f = measure_fidelity(robot, _motion(robot, stand, human.fps), human, partial.mask, keys.qpos, kf.duration,
                         targets=targets)
    assert f.faithful is False
    missed = [r for r in f.reasons if r.startswith("key 1 (1.00 s) right arm")]
    assert missed and "deg off" in missed[0]
    plan = Plan(human, _motion(robot, stand, human.fps), {"passed": True, "reasons": []}, key_mask=partial.mask,
                fidelity=f.to_dict())
    assert plan.safe and not plan.passed and plan.verdict == UNFAITHFUL


def test_a_nearest_reachable_pose_far_from_its_key_does_not_stand_for_it(wave):
    """A key solution that is nowhere near its key (the stand, for the wave's raised arm) must
    not make a plan that holds it faithful: "nearest reachable" has a bound."""
    robot, kf, partial, human, targets, frames, keys = wave
    poor = keys.qpos.copy()
    poor[1] = keys.qpos[0]
    T = human.num_frames
    idx = np.clip(np.searchsorted(frames, np.arange(T), side="right") - 1, 0, len(frames) - 1)
    f = measure_fidelity(robot, _motion(robot, poor[idx], human.fps), human, partial.mask, poor, kf.duration,
                         targets=targets)
    assert f.faithful is False
    beyond = [r for r in f.reasons if r.startswith("key 1 (1.00 s) right arm") and "cannot make this key" in r]
    assert beyond, f.reasons


def test_a_slowed_plan_past_the_allowed_stretch_is_unfaithful(wave):
    robot, kf, partial, human, targets, frames, keys = wave
    T = human.num_frames
    slow = np.repeat(keys.qpos[[-1]], 2 * T, axis=0)
    src = np.linspace(0, (T - 1) / human.fps, 2 * T)
    rm = RobotMotion(slow, human.fps, robot.joint_names, robot=robot.name, meta={"source_time_s": src.tolist()})
    f = measure_fidelity(robot, rm, human, partial.mask, keys.qpos, kf.duration, targets=targets)
    assert any("asked duration" in r for r in f.reasons) and f.stretch > 1.9


def test_no_keys_is_not_judged():
    robot = load_robot("humo20")
    human = Motion(np.zeros((3, 21, 3), np.float32), 25.0, CANONICAL)
    rm = RobotMotion(np.repeat(robot.posture()[None], 3, axis=0), 25.0, robot.joint_names)
    f = measure_fidelity(robot, rm, human, np.zeros((3, 21), bool))
    assert f.faithful is None and "no keys" in f.reason
