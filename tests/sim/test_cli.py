import json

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
