"""``humotion info`` and a wrong ``$HUMOTION_SHARED``."""

import pytest

from humotion.pipeline.bundled import bundled_keyframes
from humotion.pipeline.cli import main


def test_info_lists_actions_robots_and_bundled_keyframes(capsys):
    from humotion.model import load_model

    assert main(["info"]) == 0
    out = capsys.readouterr().out
    actions_line = next(line for line in out.splitlines() if line.startswith("actions ("))
    for label in load_model().actions:
        assert label in actions_line
    assert "humo20    20 DoF" in out and "humo20.xml" in out  # the bundled humo20 (20 servos)
    for robot in ("op3", "g1"):
        assert f"  {robot} " in out
    keys_line = next(line for line in out.splitlines() if line.startswith("bundled keyframes"))
    assert bundled_keyframes() and all(name in keys_line for name in bundled_keyframes())


@pytest.mark.parametrize("kind", ["missing", "file", "no data"])
def test_a_wrong_humotion_shared_is_an_error_naming_it(kind, tmp_path, monkeypatch, capsys):
    target = tmp_path / "shared"
    if kind == "file":
        target.write_text("")
    elif kind == "no data":
        (target / "robots").mkdir(parents=True)
    monkeypatch.setenv("HUMOTION_SHARED", str(target))
    assert main(["info"]) == 2
    err = capsys.readouterr().err
    assert "HUMOTION_SHARED" in err and str(target) in err


def test_a_wrong_humotion_shared_is_not_replaced_by_the_default(tmp_path, monkeypatch):
    from humotion.errors import ConfigError
    from humotion.motion.datasets import shared_root

    monkeypatch.setenv("HUMOTION_SHARED", str(tmp_path / "nowhere"))
    with pytest.raises(ConfigError) as e:
        shared_root()
    assert e.value.field == "HUMOTION_SHARED"


def test_a_good_humotion_shared_is_used(tmp_path, monkeypatch):
    from humotion.motion.datasets import shared_root

    (tmp_path / "data").mkdir()
    monkeypatch.setenv("HUMOTION_SHARED", str(tmp_path))
    assert shared_root() == tmp_path
