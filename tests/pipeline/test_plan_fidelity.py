"""Plans that do what the keys ask: a clap on the OP3 from a model candidate, hands that meet,
the verdict and the exit code."""

import warnings

import mujoco
import numpy as np
import pytest

from humotion.pipeline.cli import main
from humotion.pipeline.planner import plan
from humotion.retarget.hands import hands_apart
from humotion.retarget.robots import frame_type_of, load_robot
from humotion.retarget.targets import frame_pose

CLAP = """
duration: 5.0
fps: 25
keys:
  - {time: 0.0, pose: stand}
  - time: 1.2
    joints: {l_wrist: [0.32, 0.03, 1.28], r_wrist: [0.32, -0.03, 1.28]}
  - time: 2.0
    joints: {l_wrist: [0.26, 0.32, 1.30], r_wrist: [0.26, -0.32, 1.30]}
  - time: 2.8
    joints: {l_wrist: [0.32, 0.03, 1.28], r_wrist: [0.32, -0.03, 1.28]}
  - {time: 5.0, pose: stand}
"""


def _at(p, t_s: float) -> np.ndarray:
    src = np.asarray(p.robot_motion.meta.get("source_time_s") or np.arange(p.robot_motion.num_frames) / p.robot_motion.fps)
    return p.robot_motion.qpos[int(np.argmin(np.abs(src - t_s)))]


def _wrist_gap(robot, p, t_s: float) -> float:
    m, d = robot.model, mujoco.MjData(robot.model)
    d.qpos[:] = _at(p, t_s)
    mujoco.mj_kinematics(m, d)
    a, b = (frame_pose(m, d, t.frame, frame_type_of(m, t.frame, t.frame_type))[0]
            for t in (robot.config.target("l_wrist"), robot.config.target("r_wrist")))
    return float(np.linalg.norm(a - b))


@pytest.mark.parametrize("name", ["op3", "humo20"])
def test_a_clap_plans_from_a_model_candidate_and_the_hands_meet(tmp_path, name):
    """Together at the clap (the hands' geoms within 15 mm of the IK's margin; humo20's wrists
    within the issue's 40 mm), then apart."""
    warnings.simplefilter("ignore")
    keys = tmp_path / "clap.yaml"
    keys.write_text(CLAP)
    robot = load_robot(name)
    p = plan(keys, robot, samples=2, out=None, render=False, progress=False)
    assert p.passed, p.validation["reasons"] + p.fidelity["reasons"]
    assert p.meta["synthesizer"] == "model" and p.meta["fallback"] is None
    assert hands_apart(robot, _at(p, 1.2)) < robot.config.collision_margin + 0.015
    if name == "humo20":
        assert _wrist_gap(robot, p, 1.2) < 0.04
    assert _wrist_gap(robot, p, 2.0) > 0.15


def test_plan_exits_1_when_the_plan_is_slower_than_allowed(tmp_path, capsys):
    """A verdict is a promise: a safe plan that needs more time than --max-stretch allows is
    unfaithful, exit 1, and the console says so first."""
    warnings.simplefilter("ignore")
    keys = tmp_path / "fast.yaml"
    keys.write_text("duration: 1.0\nfps: 25\nkeys:\n  - {time: 0.0, pose: stand}\n  - {time: 0.5, pose: arms-up}\n"
                    "  - {time: 1.0, pose: stand}\n")
    code = main(["plan", str(keys), "--samples", "1", "--no-render", "--no-repair", "--max-stretch", "1.0",
                 "--out", str(tmp_path / "o")])
    out = capsys.readouterr().out
    assert code == 1 and "UNFAITHFUL" in out.splitlines()[1] and "asked duration" in out
