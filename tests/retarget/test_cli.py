"""`humotion retarget` and `humotion robot-config` end to end (real files, real processes)."""

import json

import numpy as np
import pytest

from humotion.motion.io import save_motion
from humotion.motion.robot_motion import RobotMotion
from humotion.pipeline.cli import main
from humotion.retarget.robots import load_robot, robot_config_path

from rt_helpers import motion_from, standing


@pytest.fixture()
def clip(tmp_path):
    p = standing(20)
    p[:, :, 0] += np.linspace(0, 0.05, 20)[:, None]
    return save_motion(motion_from(p), tmp_path / "clips" / "sway.npz")


def test_retarget_writes_npz_csv_and_metrics(clip, tmp_path):
    out = tmp_path / "out"
    assert main(["retarget", str(clip), "--robot", "humo20", "--out", str(out)]) == 0
    rm = RobotMotion.load(out / "robot_motion.npz")
    robot = load_robot("humo20")
    assert rm.qpos.shape == (20, 27) and rm.joint_names == robot.joint_names
    rows = (out / "robot_motion.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert header[:7] == ["root_x", "root_y", "root_z", "root_qw", "root_qx", "root_qy", "root_qz"]
    assert header[7:] == list(robot.joint_names) and len(rows) == 21
    np.testing.assert_allclose(np.array(rows[5].split(","), float), rm.qpos[4], atol=1e-5)
    metrics = json.loads((out / "retarget_metrics.json").read_text())
    for key in ("frames_per_second", "hand_error_mean_mm", "joint_limit_violations", "velocity_limit_violations",
                "self_collision_frames", "foot_sliding_mean_mm_per_frame", "floor_penetration_mm", "jitter_rad_s2"):
        assert key in metrics
    assert metrics["frames_per_second"] > 0 and metrics["joint_limit_violations"] == 0


def test_retarget_playback_uses_the_playback_limits(tmp_path):
    from humotion.retarget.retarget import stand_motion

    lifted = stand_motion(30).positions.copy()  # arms swung up fast: the servo-speed plan runs at 4.8 rad/s
    for j, dz in (("l_wrist", 0.5), ("r_wrist", 0.5), ("l_elbow", 0.25), ("r_elbow", 0.25)):
        k = list(stand_motion(1).skeleton.names).index(j)
        lifted[10:, k, 2] += dz
    clip = save_motion(motion_from(lifted), tmp_path / "lift.npz")
    out_servo, out_play = tmp_path / "servo", tmp_path / "play"
    assert main(["retarget", str(clip), "--robot", "humo20", "--out", str(out_servo)]) == 0
    assert main(["retarget", str(clip), "--robot", "humo20", "--out", str(out_play), "--playback"]) == 0
    fast = np.abs(np.diff(RobotMotion.load(out_servo / "robot_motion.npz").joint_angles, axis=0)).max() * 30
    slow = np.abs(np.diff(RobotMotion.load(out_play / "robot_motion.npz").joint_angles, axis=0)).max() * 30
    assert fast > 4.0 and slow <= 3.0 + 1e-6
    assert json.loads((out_play / "retarget_metrics.json").read_text())["velocity_limit_violations"] == 0


def test_retarget_check_writes_the_verdict(tmp_path, capsys):
    from humotion.retarget.retarget import stand_motion

    clip = save_motion(stand_motion(20), tmp_path / "stand.npz")
    out = tmp_path / "out"
    assert main(["retarget", str(clip), "--check", "--out", str(out)]) == 0
    verdict = json.loads((out / "validation.json").read_text())
    assert verdict["passed"] and verdict["details"]["frames"] == 20 and "physics check: PASSED" in capsys.readouterr().out


def test_retarget_folder_in_worker_processes(clip, tmp_path, capsys):
    save_motion(motion_from(standing(15)), clip.parent / "still.npz")
    out = tmp_path / "many"
    assert main(["retarget", str(clip.parent), "--robot", "humo20", "--out", str(out), "--workers", "2"]) == 0
    for name in ("sway", "still"):
        assert (out / name / "robot_motion.npz").exists() and (out / name / "retarget_metrics.json").exists()
    assert "retargeted 2 of 2" in capsys.readouterr().out
    assert (out / "manifest.csv").read_text().count("\n") == 3


def test_retarget_tree_mirrors_it_and_exits_1_when_a_clip_fails(tmp_path, capsys):
    src = tmp_path / "clips"
    save_motion(motion_from(standing(10)), src / "sub" / "still.npz")
    (src / "sub" / "deeper").mkdir()
    (src / "sub" / "deeper" / "broken.bvh").write_text("HIERARCHY\nROOT hips\n{\n")
    out = tmp_path / "out"
    assert main(["retarget", str(src), "--out", str(out)]) == 2
    assert "add --recursive" in capsys.readouterr().err
    assert main(["retarget", str(src), "--recursive", "--out", str(out), "--workers", "2"]) == 1
    text = capsys.readouterr().out
    assert "failed sub/deeper/broken.bvh" in text and "retargeted 1 of 2 clips" in text
    assert (out / "sub" / "still" / "robot_motion.npz").exists() and not (out / "sub" / "deeper" / "broken").exists()
    rows = (out / "manifest.csv").read_text().splitlines()
    assert rows[1].startswith("sub/deeper/broken.bvh,sub/deeper/broken,failed,") and ",ok,," in rows[2]


def test_engine_ray_without_ray_is_a_clear_error(clip, tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "ray", None)  # as where the package is not installed
    out = tmp_path / "out"
    assert main(["retarget", str(clip.parent), "--engine", "ray", "--out", str(out)]) == 2
    assert "pip install 'humotion[ray]'" in capsys.readouterr().err and not out.exists()
    assert main(["retarget", str(clip.parent), "--address", "auto", "--out", str(out)]) == 2
    assert "--address is for --engine ray" in capsys.readouterr().err


def test_bad_inputs_exit_2_with_a_message(tmp_path, capsys):
    assert main(["retarget", str(tmp_path / "none.bvh"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: x\n")
    (tmp_path / "c.npz").write_bytes(b"")
    assert main(["retarget", str(tmp_path / "c.npz"), "--robot", str(robot_config_path("humo20").parent / "humo20.xml"),
                 "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "bad.yaml" in capsys.readouterr().err


def test_robot_config_proposal_loads_and_retargets(tmp_path, clip):
    xml = robot_config_path("humo20").parent / "humo20.xml"
    out = tmp_path / "proposed.yaml"
    assert main(["robot-config", str(xml), "--out", str(out)]) == 0
    text = out.read_text()
    assert "root_body: body_link" in text and "l_knee: {frame: hm_l_knee, type: site" in text
    robot = load_robot(xml, out)
    assert main(["retarget", str(clip), "--robot", str(xml), "--config", str(out), "--out", str(tmp_path / "o")]) == 0
    assert {"l_foot_long", "l_foot_wide"} <= set(robot.config.feet[0].geoms)
    # the forearms are kept off the trunk and the head
    trunk_pairs = [(a, b) for a, b in robot.config.collision_pairs if {"body_link", "head_tilt_link"} <= set(b)]
    assert {"l_el_link", "r_el_link"} <= {g for a, _ in trunk_pairs for g in a}


def test_robot_config_warns_where_the_mjcf_reads_its_ranges_as_degrees(tmp_path, capsys):
    """dm_control's CMU 2019 humanoid writes its joint ranges in radians with no
    ``<compiler angle="radian"/>``: MuJoCo reads them as degrees, every joint moves about a
    degree, and `--verify` found every arm "at its limit". robot-config says why, on the console."""
    from test_frames import humanoid_xml

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml().replace('<compiler angle="radian"/>', ""))
    assert main(["robot-config", str(xml), "--out", str(tmp_path / "p.yaml")]) == 0
    out = capsys.readouterr().out
    assert "WARNING: " in out and "the MJCF states angles in degrees" in out and "-2 .. 2 as degrees" in out
    xml.write_text(humanoid_xml())
    assert main(["robot-config", str(xml), "--out", str(tmp_path / "q.yaml")]) == 0
    assert "WARNING" not in capsys.readouterr().out
