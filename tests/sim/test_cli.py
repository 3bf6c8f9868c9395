import io
import json
import sys

from humotion.pipeline.cli import main
from humotion.sim import scenarios


def test_check_writes_verdict_and_plots(sim, standing, leaning, tmp_path):
    ok = standing.save(tmp_path / "stand.npz")
    assert main(["check", str(ok), "--robot", "humo20", "--out", str(tmp_path / "a")]) == 0
    data = json.loads((tmp_path / "a" / "validation.json").read_text())
    assert data["passed"] is True
    for png in ("support.png", "margin.png", "torque.png"):
        assert (tmp_path / "a" / png).stat().st_size > 1000

    bad = leaning.save(tmp_path / "lean.npz")
    assert main(["check", str(bad), "--out", str(tmp_path / "b")]) == 1  # robot from the file
    assert json.loads((tmp_path / "b" / "validation.json").read_text())["passed"] is False


def test_check_repair_writes_the_fixed_motion(leaning, tmp_path):
    bad = leaning.save(tmp_path / "lean.npz")
    assert main(["check", str(bad), "--robot", "humo20", "--out", str(tmp_path / "r"), "--repair"]) == 0
    assert (tmp_path / "r" / "repaired.npz").exists()
    assert json.loads((tmp_path / "r" / "repair.json").read_text())["repaired"] is True


def test_bad_input_exits_2(tmp_path, capsys):
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    assert main(["check", str(tmp_path / "x.npz"), "--robot", "humo20", "--out", str(tmp_path)]) == 2
    assert main(["check", str(tmp_path / "missing.npz"), "--robot", "humo20", "--out", str(tmp_path)]) == 2
    assert "missing.npz" in capsys.readouterr().err


def test_play_renders_an_mp4(sim, tmp_path, monkeypatch):
    import imageio.v3 as iio

    monkeypatch.delenv("DISPLAY", raising=False)
    f = scenarios.standing(sim, seconds=0.2, fps=20.0).save(tmp_path / "s.npz")
    assert main(["play", str(f), "--out", str(tmp_path / "s.mp4"), "--width", "64", "--height", "48"]) == 0
    assert iio.imread(tmp_path / "s.mp4").shape[0] == 4


def _robot_elsewhere(tmp_path):
    """humo20's MJCF copied to a folder of its own as my_robot.xml, and its config as my_robot.yaml
    (not retarget.yaml: nothing beside the MJCF for humotion to find)."""
    import shutil

    from humotion.retarget.robots import robot_config_path

    folder = tmp_path / "robot"
    folder.mkdir()
    shutil.copy(robot_config_path("humo20").parent / "humo20.xml", folder / "my_robot.xml")
    shutil.copy(robot_config_path("humo20"), folder / "my_robot.yaml")
    return folder / "my_robot.xml", folder / "my_robot.yaml"


def test_check_takes_the_robot_config(sim, standing, tmp_path, capsys):
    mjcf, config = _robot_elsewhere(tmp_path)
    f = standing.save(tmp_path / "stand.npz")
    base = ["check", str(f), "--robot", str(mjcf), "--no-dynamic"]
    assert main(base + ["--config", str(config), "--out", str(tmp_path / "a")]) == 0
    assert json.loads((tmp_path / "a" / "validation.json").read_text())["passed"] is True


def test_play_takes_the_robot_config(sim, tmp_path, monkeypatch):
    import imageio.v3 as iio

    monkeypatch.delenv("DISPLAY", raising=False)
    mjcf, config = _robot_elsewhere(tmp_path)
    f = scenarios.standing(sim, seconds=0.2, fps=20.0).save(tmp_path / "s.npz")
    out = tmp_path / "s.mp4"
    assert main(["play", str(f), "--robot", str(mjcf), "--config", str(config), "--out", str(out),
                 "--width", "64", "--height", "48"]) == 0
    assert iio.imread(out).shape[0] == 4


def test_config_alone_means_its_own_mjcf(sim, standing, tmp_path):
    """A motion made for a robot nobody bundled names it by the config's name only: --config
    without --robot checks it on the config's own MJCF."""
    mjcf, config = _robot_elsewhere(tmp_path)
    text = config.read_text().replace("robot: humo20", "robot: my_robot").replace("mjcf: humo20.xml", "mjcf: my_robot.xml")
    config.write_text(text)
    standing.robot = "my_robot"
    f = standing.save(tmp_path / "stand.npz")
    assert main(["check", str(f), "--config", str(config), "--no-dynamic", "--out", str(tmp_path / "a")]) == 0
    assert json.loads((tmp_path / "a" / "validation.json").read_text())["passed"] is True


def test_a_config_beside_the_mjcf_is_found_without_config(sim, standing, tmp_path):
    mjcf, config = _robot_elsewhere(tmp_path)
    f = standing.save(tmp_path / "stand.npz")
    argv = ["check", str(f), "--robot", str(mjcf), "--no-dynamic", "--out", str(tmp_path / "a")]
    config.rename(mjcf.parent / "retarget.yaml")
    assert main(argv) == 0


class _Terminal(io.StringIO):
    """stderr as a terminal (where progress bars are shown), keeping what is written."""

    def isatty(self):
        return True


def test_play_shows_progress_on_a_terminal_and_none_with_quiet(sim, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    f = scenarios.standing(sim, seconds=0.2, fps=20.0).save(tmp_path / "s.npz")
    for quiet in (False, True):
        err = _Terminal()
        monkeypatch.setattr(sys, "stderr", err)
        argv = ["play", str(f), "--side-by-side", "--out", str(tmp_path / f"s{quiet}.mp4"), "--width", "64",
                "--height", "48"]
        assert main(argv + (["--quiet"] if quiet else [])) == 0
        shown = err.getvalue()
        if quiet:
            assert shown == ""
        else:
            assert "render:" in shown and "/4" in shown and "physics playback:" in shown
