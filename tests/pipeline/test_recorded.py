"""`humotion plan` on a recorded motion: retargeted for playback, checked, repaired if needed."""

import warnings

import pytest

from humotion.motion.canonical import to_canonical
from humotion.motion.io import load_motion
from humotion.pipeline.cli import main
from humotion.pipeline.planner import is_motion_file, plan


def test_a_recorded_bow_plans_to_a_playable_motion(shared_data, tmp_path):
    clip = shared_data / "bandai-namco-1" / "data" / "dataset-1_bow_happy_001.bvh"
    if not clip.is_file():
        pytest.skip(f"{clip} is absent")
    warnings.simplefilter("ignore")
    result = plan(clip, "humo20", out=None, render=False, progress=False)
    human = to_canonical(load_motion(clip))
    assert result.meta["synthesizer"] == "recorded motion" and len(result.candidates) == 1
    assert result.human.num_frames == human.num_frames
    # evenly spaced frames of the recording stand in for keys: the robot follows them
    assert result.fidelity["keys"] and result.fidelity["final_joint_error_rad"] is None
    assert result.passed, result.validation["reasons"] + result.fidelity["reasons"]
    speeds = abs(result.robot_motion.joint_angles[1:] - result.robot_motion.joint_angles[:-1]).max()
    assert speeds * result.robot_motion.fps <= 4.8 * 1.001 or result.meta["repaired"]  # the servo's speed


def test_motion_files_are_told_from_keyframes(tmp_path):
    assert is_motion_file("walk.bvh") and is_motion_file("clip.npz") and is_motion_file("x.TXT")
    assert not is_motion_file("wave.yaml") and not is_motion_file("wave")


def test_a_folder_is_bad_input(tmp_path, capsys):
    assert main(["plan", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert "is a folder" in capsys.readouterr().err
