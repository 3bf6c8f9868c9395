"""``humotion export``: plan.npz / robot_motion.npz to GMR pickle, tracking CSV and rig BVH."""

import numpy as np
import pytest

import humotion
from humotion.motion.bvh_rig import rig_bvh_text
from humotion.pipeline.cli import main
from humotion.pipeline.plan_file import Plan
from humotion.retarget.export import read_gmr_pkl, read_tracking_csv
from humotion.retarget.retarget import retarget, stand_motion


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A plan.npz and a robot_motion.npz of a humo20 standing still."""
    tmp = tmp_path_factory.mktemp("export")
    human = stand_motion(20, 25.0)
    rm = retarget(human, "humo20").motion
    plan = Plan(human, rm, {"passed": True, "reasons": []})
    return plan, plan.save(tmp / "plan.npz"), rm.save(tmp / "robot_motion.npz")


def test_gmr_pkl_from_a_plan(files, tmp_path):
    plan, plan_path, _ = files
    assert main(["export", str(plan_path), "--format", "gmr-pkl", "--out", str(tmp_path / "p.pkl")]) == 0
    data = read_gmr_pkl(tmp_path / "p.pkl")
    np.testing.assert_array_equal(data["dof_pos"], plan.robot_motion.joint_angles)
    assert data["fps"] == 25 and data["link_body_list"][0] == "body_link"


def test_csv_from_a_robot_motion(files, tmp_path):
    plan, _, rm_path = files
    assert main(["export", str(rm_path), "--format", "csv", "--out", str(tmp_path / "m.csv")]) == 0
    assert (tmp_path / "m.joints.json").exists()
    np.testing.assert_allclose(read_tracking_csv(tmp_path / "m.csv").qpos, plan.robot_motion.qpos, atol=1e-8)


def test_bvh_from_a_plan_reads_back_as_its_human(files, tmp_path):
    plan, plan_path, _ = files
    out = tmp_path / "h.bvh"
    assert main(["export", str(plan_path), "--format", "bvh", "--out", str(out)]) == 0
    assert out.read_text() == rig_bvh_text(plan.human)
    back = humotion.load_motion(out)
    known = back.mask.all(axis=0)
    assert known.sum() >= 19
    assert np.abs(back.positions[:, known] - plan.human.positions[:, known]).max() < 1e-3


def test_bvh_from_a_motion_file(tmp_path):
    from humotion.motion.io import save_motion

    human = stand_motion(10, 25.0)
    save_motion(human, tmp_path / "human.npz")
    assert main(["export", str(tmp_path / "human.npz"), "--format", "bvh", "--out", str(tmp_path / "h.bvh")]) == 0
    assert (tmp_path / "h.bvh").read_text() == rig_bvh_text(human)


def test_the_python_api_exports_too(files, tmp_path):
    _, plan_path, _ = files
    assert humotion.export(plan_path, "csv", tmp_path / "a.csv") == [tmp_path / "a.csv", tmp_path / "a.joints.json"]


@pytest.mark.parametrize("source, fmt, message", [
    ("robot_motion.npz", "bvh", "holds no human motion"),
    ("missing.npz", "csv", "no such file"),
])
def test_bad_input_exits_2_and_writes_nothing(files, tmp_path, capsys, source, fmt, message):
    _, plan_path, _ = files
    out = tmp_path / "x.out"
    assert main(["export", str(plan_path.parent / source), "--format", fmt, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_robot_formats_need_a_robot_motion(files, tmp_path, capsys):
    bvh = tmp_path / "h.bvh"
    humotion.export(files[1], "bvh", bvh)
    assert main(["export", str(bvh), "--format", "gmr-pkl", "--out", str(tmp_path / "x.pkl")]) == 2
    assert "export a plan.npz or robot_motion.npz" in capsys.readouterr().err


def test_out_must_be_a_file(files, tmp_path, capsys):
    assert main(["export", str(files[1]), "--format", "csv", "--out", str(tmp_path)]) == 2
    assert "--out names a folder" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_unknown_format_is_refused(files, tmp_path):
    with pytest.raises(SystemExit) as e:
        main(["export", str(files[1]), "--format", "fbx", "--out", str(tmp_path / "x")])
    assert e.value.code == 2
