"""``humotion inspect`` reads every file humotion writes."""

import pickle
import subprocess
import sys

import numpy as np
import pytest

from humotion.motion.bvh_rig import write_rig_bvh
from humotion.motion.io import save_motion
from humotion.pipeline.cli import main
from humotion.pipeline.plan_file import SCHEMA_VERSION, Plan
from humotion.retarget.export import write_gmr_pkl, write_tracking_csv
from humotion.retarget.output import robot_motion_csv
from humotion.retarget.retarget import retarget, stand_motion
from humotion.retarget.robots import load_robot


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """One file of every kind humotion writes, of a humo20 standing still for 20 frames at 25 fps."""
    tmp = tmp_path_factory.mktemp("inspect")
    human = stand_motion(20, 25.0)
    rm = retarget(human, "humo20").motion
    Plan(human, rm, {"passed": False, "reasons": ["fell at 0.4 s"]}).save(tmp / "plan.npz")
    rm.save(tmp / "robot_motion.npz")
    (tmp / "robot_motion.csv").write_text(robot_motion_csv(rm))
    write_gmr_pkl(rm, load_robot("humo20"), tmp / "motion.pkl")
    write_tracking_csv(rm, tmp / "tracking.csv")
    save_motion(human, tmp / "human.npz")
    write_rig_bvh(human, tmp / "human.bvh")
    return tmp


def _inspect(path, capsys) -> str:
    assert main(["inspect", str(path)]) == 0
    return capsys.readouterr().out


def test_plan(written, capsys):
    out = _inspect(written / "plan.npz", capsys)
    assert f"plan (schema {SCHEMA_VERSION}): physics check failed: fell at 0.4 s" in out
    assert "human motion:" in out and "frames 20 at 25 fps = 0.80 s, action stand" in out
    assert "robot humo20: frames 20 at 25 fps" in out and "joints 20: head_pan" in out


@pytest.mark.parametrize("name, kind", [
    ("robot_motion.npz", "robot humo20: frames 20 at 25 fps"),
    ("tracking.csv", "tracking CSV (BeyondMimic / mjlab"),
    ("motion.pkl", "GMR motion pickle: 21 bodies (body_link"),
    ("robot_motion.csv", "robot-motion CSV (header, quaternion wxyz)"),
])
def test_robot_motions(written, capsys, name, kind):
    out = _inspect(written / name, capsys)
    assert kind in out and "frames 20" in out and "joints 20" in out
    assert "root height z 0.2" in out  # humo20's pelvis stands about 0.27 m up


def test_the_headered_csv_says_it_has_no_fps(written, capsys):
    assert "(fps not stored in this file)" in _inspect(written / "robot_motion.csv", capsys)


@pytest.mark.parametrize("name", ["human.npz", "human.bvh"])
def test_human_motions(written, capsys, name):
    out = _inspect(written / name, capsys)
    assert "frames 20 at 25 fps = 0.80 s" in out and "joints 21: pelvis" in out


def test_a_plan_is_read_without_the_pipeline(written):
    code = ("import argparse, sys; from humotion.motion.cli import run_inspect; "
            f"run_inspect(argparse.Namespace(file={str(written / 'plan.npz')!r}, raw=False, unit_scale=None)); "
            "assert not [m for m in sys.modules if m.startswith('humotion.pipeline')], 'pipeline imported'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "plan (schema" in result.stdout


def test_unknown_npz_pickle_and_orphan_csv_exit_2(written, tmp_path, capsys):
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    (tmp_path / "evil.pkl").write_bytes(pickle.dumps(print))
    (tmp_path / "orphan.csv").write_text("0,0,0,0,0,0,1\n")
    for name, message in (("other.npz", "not a humotion .npz"), ("evil.pkl", "refusing to load builtins.print"),
                          ("orphan.csv", "needs its sidecar orphan.joints.json")):
        assert main(["inspect", str(tmp_path / name)]) == 2
        assert message in capsys.readouterr().err


HEAVY = ("torch", "mujoco", "mink")


@pytest.mark.parametrize("name", ["plan.npz", "robot_motion.npz", "robot_motion.csv", "motion.pkl", "tracking.csv",
                                  "human.npz", "human.bvh"])
def test_inspect_imports_neither_torch_nor_mujoco_nor_mink(written, name):
    code = ("import sys; from humotion.pipeline.cli import main; "
            f"rc = main(['inspect', {str(written / name)!r}]); "
            f"heavy = sorted(set({HEAVY!r}) & set(sys.modules)); assert rc == 0 and not heavy, (rc, heavy)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
