"""`humotion stream` through the project CLI: dry run, virtual bus, reports, exit codes; --config
(the robot config's ranges are the limits)."""

import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hw_helpers import make_motion

from humotion.hardware.servo_map import default_servo_map_path
from humotion.hardware.virtual_bus import VirtualServoBus
from humotion.motion.robot_motion import RobotMotion
from humotion.pipeline.cli import main
from humotion.retarget.robots import robot_config_path

HUMO20_CONFIG = str(robot_config_path("humo20"))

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
    # --accept-degraded: this machine's load is not what is tested here.
    report, log = tmp_path / "r.json", tmp_path / "log.csv"
    assert main(["stream", motion_file, "--virtual", "--rate", "100", "--report", str(report), "--log", str(log),
                 "--accept-degraded"]) == 0
    data = json.loads(report.read_text())
    assert data["target"] == "virtual" and data["rate_hz"] == 100 and data["cycles"] > 40
    assert data["stopped_reason"] in ("completed", "degraded") and data["bytes_received"] > 0
    assert data["status_timeout_ms"] == 20.0  # two 10 ms cycles: the bus models a 1 ms adapter, no long timeout
    assert data["end_action"] == "holding the last goal"
    captured = capsys.readouterr()
    assert "stream virtual:" in captured.out + captured.err and log.exists()


def test_a_torque_off_not_read_back_from_every_servo_exits_3(servo_map, motion_file, tmp_path, capsys):
    # Servo 11 falls silent as the end's torque off reaches it: the run is not done (it was
    # exit 0, "torque off").
    from humotion.hardware import protocol as P

    report = tmp_path / "r.json"
    with VirtualServoBus(servo_map.ids) as bus:
        bus.on_instruction("WRITE", lambda: bus.remove_servo(11), servo_id=P.BROADCAST_ID)
        assert main(["stream", motion_file, "--port", bus.port, "--on-end", "torque_off", "--accept-degraded",
                     "--report", str(report)]) == 3
    err = capsys.readouterr().err
    assert "hardware fault: torque state unconfirmed after the stop" in err and "servo 11 (r_hip_pitch)" in err
    data = json.loads(report.read_text())
    assert data["stopped_reason"] == "fault" and data["fault_phase"] == "after streaming"
    assert data["torque_state"]["r_hip_pitch"].startswith("no status packet")


def test_a_degraded_run_exits_4_unless_accepted(servo_map, motion_file, tmp_path, capsys):
    # Every reply of servo 20 comes 9 ms late: no cycle fits its 8 ms slot.
    report = tmp_path / "r.json"
    with VirtualServoBus(servo_map.ids) as bus:
        bus.delay_reply(20, 0.009, count=10**6)
        assert main(["stream", motion_file, "--port", bus.port, "--report", str(report)]) == 4
        err = capsys.readouterr().err
        assert "humotion stream: degraded: ran at" in err and "stopped: degraded (ran at" in err
        data = json.loads(report.read_text())
        assert data["stopped_reason"] == "degraded" and not data["degraded_accepted"]
        assert main(["stream", motion_file, "--port", bus.port, "--accept-degraded", "--report", str(report)]) == 0
    data = json.loads(report.read_text())
    assert data["stopped_reason"] == "degraded" and data["degraded_accepted"]


def test_the_summary_names_clamped_goals(servo_map, tmp_path, capsys):
    path = str(make_motion(servo_map, seconds=0.4, amplitude=1.5).save(tmp_path / "wide.npz"))
    assert main(["stream", path, "--dry-run"]) == 0
    captured = capsys.readouterr()
    assert "target values of the motion were outside the servo limits and were clamped" in captured.err
    clamped = int(captured.out.split("goals clamped ")[1].split(",")[0])
    assert clamped > 0 and "goals out of limits" not in captured.out


def test_missing_servo_exits_3_with_the_servo_named(servo_map, motion_file, tmp_path, capsys):
    report = tmp_path / "r.json"
    with VirtualServoBus([i for i in servo_map.ids if i != 20]) as bus:
        code = main(["stream", motion_file, "--port", bus.port, "--report", str(report)])
    assert code == 3
    err = capsys.readouterr().err
    assert "servo 20 (head_tilt) did not answer a ping" in err and "stopped: fault before streaming" in err
    data = json.loads(report.read_text())
    assert data["stopped_reason"] == "fault" and data["cycles"] == 0
    assert data["fault_cycle"] is None and data["fault_phase"] == "before streaming"


def test_bad_inputs_exit_2(servo_map, motion_file, tmp_path, capsys):
    assert main(["stream", str(tmp_path / "nope.npz"), "--dry-run"]) == 2
    bad_map = tmp_path / "map.yaml"
    bad_map.write_text("robot: x\njoints:\n  a: {id: 1, lower: 1, upper: 0}\n")
    assert main(["stream", motion_file, "--dry-run", "--servo-map", str(bad_map)]) == 2
    assert "map.yaml:3: [joints.a.lower]" in capsys.readouterr().err
    wrong = tmp_path / "wrong.npz"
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


class _Terminal(io.StringIO):
    """stderr as a terminal (where progress bars are shown), keeping what is written."""

    def isatty(self):
        return True


def test_stream_shows_a_progress_bar_on_a_terminal_and_none_with_quiet(motion_file, tmp_path, monkeypatch):
    for quiet in (False, True):
        err = _Terminal()
        monkeypatch.setattr(sys, "stderr", err)
        report = tmp_path / f"r{quiet}.json"
        argv = ["stream", motion_file, "--virtual", "--rate", "100", "--report", str(report), "--accept-degraded"]
        assert main(argv + (["--quiet"] if quiet else [])) == 0
        data = json.loads(report.read_text())
        assert data["stopped_reason"] in ("completed", "degraded") and data["motion_cycles"] > 30
        shown = err.getvalue()
        # tqdm draws "NN%|" (a degraded run's own summary, on a loaded machine, says "cycles" too)
        if quiet:
            assert "%|" not in shown
        else:
            assert "stream:" in shown and "%|" in shown


def _narrowed_config(folder):
    """humo20's retarget config in ``folder``, away from its MJCF (named by an absolute path),
    with r_sho_pitch narrowed to [-2, 2] by its joint_ranges (the bundled map says [-3, 3])."""
    text = Path(HUMO20_CONFIG).read_text()
    assert "\nmjcf: humo20.xml\n" in text and "joint_ranges" not in text
    text = text.replace("\nmjcf: humo20.xml\n", f"\nmjcf: {Path(HUMO20_CONFIG).with_name('humo20.xml')}\n")
    path = folder / "retarget.yaml"
    path.write_text(text + "\njoint_ranges:\n  r_sho_pitch: [-2.0, 2.0]\n")
    return str(path)


def test_config_ranges_are_the_limits_and_the_map_must_agree(servo_map, tmp_path, capsys):
    config = _narrowed_config(tmp_path)
    m = make_motion(servo_map, seconds=1.2, amplitude=0.1)
    t = np.arange(m.num_frames) / m.fps
    m.qpos[:, servo_map.joints.index("r_sho_pitch")] = np.minimum(3.0 * t, 2.6)  # past the config's 2.0, then held
    motion = str(m.save(tmp_path / "m.npz"))
    # The bundled map gives r_sho_pitch [-3, 3]: it disagrees with this config, named by line and field.
    assert main(["stream", motion, "--config", config, "--dry-run", "--servo-map", str(default_servo_map_path())]) == 2
    err = capsys.readouterr().err
    assert f"{default_servo_map_path()}:" in err and "[joints.r_sho_pitch.lower]" in err and config in err
    # A map that agrees (beside the config, the default); its mjcf: humo20.xml, absent here, is not read.
    bundled = default_servo_map_path().read_text()
    agreeing = bundled.replace("r_sho_pitch: {id: 1,  lower: -3.0,  upper: 3.0}", "r_sho_pitch: {id: 1,  lower: -2.0,  upper: 2.0}")
    assert agreeing != bundled
    (tmp_path / "servo_map.yaml").write_text(agreeing)
    report = tmp_path / "r.json"
    with VirtualServoBus(servo_map.ids) as bus:
        code = main(["stream", motion, "--config", config, "--port", bus.port, "--report", str(report),
                     "--accept-degraded"])
        goals = [g[1] for g in bus.goal_writes() if 1 in g]
    assert code == 0
    data = json.loads(report.read_text())
    assert data["stopped_reason"] in ("completed", "degraded") and data["motion_cycles"] > 100
    assert data["goals_clamped"] > 0 and data["targets_outside_limits"] > 0 and "r_sho_pitch" in data["targets_outside_worst"]
    lo, hi = (float(x) for x in data["targets_outside_worst"].split("limits [")[1].rstrip("]").split(","))
    assert (lo, hi) == pytest.approx((-2.0, 2.0), abs=2e-3)  # the config's, to the tick (rounded inwards)
    s = servo_map["r_sho_pitch"]
    assert max(goals) <= s.to_ticks(2.0) + 1 and min(goals) >= s.to_ticks(-2.0) - 1
    assert max(goals) >= s.to_ticks(2.0) - 1  # it did reach the config's limit


def test_a_robot_without_a_servo_map_is_told_what_to_write(servo_map, tmp_path, capsys):
    config = _narrowed_config(tmp_path)
    motion = str(make_motion(servo_map, seconds=0.4, free_joint=True).save(tmp_path / "m.npz"))
    assert main(["stream", motion, "--config", config, "--virtual"]) == 2
    err = capsys.readouterr().err
    assert f"no servo map for robot `humo20`: write {tmp_path / 'servo_map.yaml'}" in err
    assert "head_pan: {id: 1, lower: -1.57, upper: 1.57}" in err and "Traceback" not in err
    # --dry-run streams with the provisional map made from the config's ranges, and prints it.
    report = tmp_path / "r.json"
    assert main(["stream", motion, "--config", config, "--dry-run", "--report", str(report)]) == 0
    captured = capsys.readouterr()
    assert "dry run with this provisional map" in captured.err
    assert "r_sho_pitch: {id: 6, lower: -2.0, upper: 2.0}" in captured.err
    assert "dry-run: PING servo 1 (head_pan)" in captured.out
    assert json.loads(report.read_text())["stopped_reason"] == "completed"
    assert not (tmp_path / "servo_map.yaml").exists()  # nothing written for the user


def test_a_motion_for_another_robot_or_other_joints_is_refused_with_config(servo_map, tmp_path, capsys):
    m = make_motion(servo_map, seconds=0.4, free_joint=True)
    other = RobotMotion(m.qpos, m.fps, m.joint_names, robot="op3", has_free_joint=True).save(tmp_path / "op3.npz")
    assert main(["stream", str(other), "--config", HUMO20_CONFIG, "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "[robot] this motion is for robot `op3`" in err and "is for `humo20`" in err
    unnamed = RobotMotion(np.zeros((3, 2)), 30, ("a", "head_pan"), has_free_joint=False).save(tmp_path / "ab.npz")
    assert main(["stream", str(unnamed), "--config", HUMO20_CONFIG, "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "[joint_names]" in err and "it lacks head_tilt," in err and "the robot lacks a" in err
    assert main(["stream", str(other), "--dry-run"]) == 0  # without --config: the bundled map, as before
    xml = str(Path(HUMO20_CONFIG).with_name("humo20.xml"))  # a motion made for an MJCF names its path
    by_path = RobotMotion(m.qpos, m.fps, m.joint_names, robot=xml, has_free_joint=True).save(tmp_path / "xml.npz")
    assert main(["stream", str(by_path), "--config", HUMO20_CONFIG, "--dry-run"]) == 0
