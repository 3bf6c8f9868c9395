"""`humotion stream` through the project CLI: dry run, virtual bus, reports, exit codes."""

import json

import numpy as np
import pytest
from hw_helpers import make_motion

from humotion.hardware.virtual_bus import VirtualServoBus
from humotion.pipeline.cli import main

REPORT_FIELDS = {"cycles", "achieved_rate_hz", "period_jitter_p99_ms", "max_tracking_error_rad",
                 "goals_out_of_limits", "stopped_reason"}


@pytest.fixture
def motion_file(servo_map, tmp_path):
    return str(make_motion(servo_map, seconds=0.4, free_joint=True).save(tmp_path / "walk.npz"))


def test_dry_run_prints_packets_and_writes_the_report(motion_file, tmp_path, capsys):
    report = tmp_path / "r.json"
    assert main(["stream", motion_file, "--dry-run", "--report", str(report)]) == 0
    out = capsys.readouterr().out
    assert "dry-run: PING servo 1 (r_sho_pitch)" in out and "FF FF FD 00" in out
    data = json.loads(report.read_text())
    assert REPORT_FIELDS <= set(data) and data["stopped_reason"] == "completed" and data["goals_out_of_limits"] == 0


def test_virtual_bus_stream(motion_file, tmp_path, capsys):
    report, log = tmp_path / "r.json", tmp_path / "log.csv"
    assert main(["stream", motion_file, "--virtual", "--rate", "100", "--report", str(report), "--log", str(log)]) == 0
    data = json.loads(report.read_text())
    assert data["target"] == "virtual" and data["rate_hz"] == 100 and data["cycles"] > 40
    assert data["stopped_reason"] == "completed" and data["bytes_received"] > 0
    assert "stream virtual:" in capsys.readouterr().out and log.exists()


def test_missing_servo_exits_3_with_the_servo_named(servo_map, motion_file, tmp_path, capsys):
    report = tmp_path / "r.json"
    with VirtualServoBus([i for i in servo_map.ids if i != 20]) as bus:
        code = main(["stream", motion_file, "--port", bus.port, "--report", str(report)])
    assert code == 3
    assert "servo 20 (head_tilt) did not answer a ping" in capsys.readouterr().err
    data = json.loads(report.read_text())
    assert data["stopped_reason"] == "fault" and data["cycles"] == 0


def test_bad_inputs_exit_2(servo_map, motion_file, tmp_path, capsys):
    assert main(["stream", str(tmp_path / "nope.npz"), "--dry-run"]) == 2
    bad_map = tmp_path / "map.yaml"
    bad_map.write_text("robot: x\njoints:\n  a: {id: 1, lower: 1, upper: 0}\n")
    assert main(["stream", motion_file, "--dry-run", "--servo-map", str(bad_map)]) == 2
    assert "map.yaml:3: [joints.a.lower]" in capsys.readouterr().err
    wrong = tmp_path / "wrong.npz"
    from humotion.motion.robot_motion import RobotMotion

    RobotMotion(qpos=np.zeros((3, 2)), fps=30, joint_names=("a", "b"), has_free_joint=False).save(wrong)
    assert main(["stream", str(wrong), "--dry-run"]) == 2


def test_rate_can_follow_the_motion(motion_file, tmp_path):
    report = tmp_path / "r.json"
    assert main(["stream", motion_file, "--dry-run", "--rate", "motion", "--report", str(report)]) == 0
    assert json.loads(report.read_text())["rate_hz"] == 30.0
    with pytest.raises(SystemExit):
        main(["stream", motion_file, "--dry-run", "--rate", "fast"])


def test_cannot_open_port_exits_3(motion_file, capsys):
    assert main(["stream", motion_file, "--port", "/dev/does-not-exist"]) == 3
    err = capsys.readouterr().err
    assert "cannot open /dev/does-not-exist" in err and "nothing sent (the port never opened)" in err


def test_exactly_one_target_is_required(motion_file):
    with pytest.raises(SystemExit):
        main(["stream", motion_file])
    with pytest.raises(SystemExit):
        main(["stream", motion_file, "--dry-run", "--virtual"])
