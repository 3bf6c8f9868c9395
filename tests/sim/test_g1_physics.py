"""The Unitree G1 (../shared/robots/unitree_g1, no actuators in its MJCF) stands on the servos that
its bundled config (humotion/assets/robots/g1/retarget.yaml, ``actuators:``) makes the physics
check add. With the earlier gains (ankles kp 30) it toppled after 1.6 s of standing still."""

import numpy as np
import pytest

from humotion.retarget.retarget import Retargeter, stand_motion
from humotion.sim.check import check
from humotion.sim.playback import simulate
from humotion.sim.scene import build_sim_robot

STAND_S = 3.0  # the test asks for >= 2 s; a little more so a slow topple is caught too
# Slow Bandai Namco gestures (a bow, a wave, a raised hand) that stay up on the bundled servos
# with room to spare (CoM >= 5 cm inside the feet throughout); all three fell on the old gains.
GESTURES = ("dataset-1_bow_sad_001.bvh", "dataset-2_wave-right-hand_normal_026.bvh",
            "dataset-2_raise-up-right-hand_normal_053.bvh")


@pytest.fixture(scope="module")
def g1(shared):
    if not (shared / "robots" / "unitree_g1" / "g1.xml").is_file():
        pytest.skip("../shared/robots/unitree_g1/g1.xml is absent")
    retarget = Retargeter("g1")
    sim = build_sim_robot(retarget.robot)
    motion = retarget(stand_motion(frames=int(STAND_S * 30) + 1, fps=30.0)).motion
    return sim, motion, retarget


def test_bundled_servos_have_the_g1_torques(g1):
    """Standing must not be bought with torque the G1's motors do not have (published peaks)."""
    sim, _, _ = g1
    limit = dict(zip(sim.joint_names, sim.force_limits))
    assert sim.model.nu == len(sim.joint_names) == 29
    for joint, peak in limit.items():
        if "ankle" in joint:
            assert peak <= 50.0, joint
        elif "hip" in joint or "knee" in joint:
            assert peak <= 139.0, joint
        elif "waist" in joint:
            assert peak <= 88.0, joint
        elif "shoulder" in joint or "elbow" in joint or "wrist_roll" in joint:
            assert peak <= 25.0, joint
        else:  # wrist pitch and yaw
            assert peak <= 5.0, joint


def test_g1_stands_still_on_its_servos(g1):
    sim, motion, _ = g1
    pb = simulate(sim, sim.model_qpos(motion), motion.fps)
    assert pb.fell_at_s is None, pb.fall_reason
    assert pb.times[-1] >= 2.0 and pb.sim_s >= 2.0
    # Still, not merely not-yet-fallen: the pelvis stays put and every body tracks the plan.
    pelvis = pb.qpos[:, :3] - pb.qpos[0, :3]
    assert np.abs(pelvis).max() < 0.01
    assert pb.keypoint_error.max() < 0.02
    assert np.abs(pb.joint_error).max() < 0.1
    # ... and no servo is at its torque clamp while doing so.
    assert (np.abs(pb.actuator_force) < 0.9 * sim.force_limits).all()


def test_g1_standing_passes_the_check(g1):
    sim, motion, _ = g1
    v = check(motion, sim)
    assert v.dynamic_passed and v.passed, v.reasons


@pytest.fixture(scope="module")
def bandai_clips(shared_data):
    from humotion.motion.datasets import index_clips

    return {c.path.name: c for c in index_clips(shared_data, datasets=("bandai1", "bandai2"))}


@pytest.mark.parametrize("name", GESTURES)
def test_g1_plays_back_a_slow_gesture(g1, bandai_clips, name):
    from humotion.motion.datasets import load_clip

    if name not in bandai_clips:
        pytest.skip(f"{name} is not in ../shared/data")
    sim, _, retarget = g1
    motion = retarget(load_clip(bandai_clips[name])).motion
    pb = simulate(sim, sim.model_qpos(motion), motion.fps)
    assert pb.fell_at_s is None, pb.fall_reason
    assert np.abs(pb.joint_error).max() < 0.3
    assert (np.abs(pb.actuator_force) < sim.force_limits).all()
