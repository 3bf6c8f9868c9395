"""The Python API mirrors the CLI."""

import numpy as np

import humotion
import humotion.retarget.robots  # submodules stay importable beside the callable package
from humotion.motion.canonical import CANONICAL
from humotion.motion.poses import pose


def test_api_mirrors_the_cli(tmp_path):
    stand = humotion.Motion(np.repeat(pose("stand")[None], 20, axis=0), 25.0, CANONICAL)
    result = humotion.retarget(stand, "humo20")  # the package is callable
    assert result.motion.qpos.shape == (20, 27)
    assert result.metrics.joint_limit_violations == 0
    validation = humotion.check(result.motion, "humo20")
    assert validation.passed, validation.reasons  # standing still is safe
    report = humotion.stream(result.motion, "dry-run")
    assert report.stopped_reason == "completed" and report.goals_out_of_limits == 0
    assert callable(humotion.plan) and humotion.retarget.load_robot("humo20").name == "humo20"
