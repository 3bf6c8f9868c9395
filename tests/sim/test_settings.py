import pytest

from humotion.errors import ConfigError
from humotion.sim.settings import DEFAULTS_PATH, load_settings


def test_defaults_load():
    s = load_settings()
    assert s.torque_ratio_max == 1.0 and s.repair.max_rounds >= 1


def test_unknown_and_bad_fields_are_named(tmp_path):
    text = DEFAULTS_PATH.read_text()
    bad = tmp_path / "s.yaml"
    bad.write_text(text + "\nsurprise: 1\n")
    with pytest.raises(ConfigError, match="surprise"):
        load_settings(bad)
    bad.write_text(text.replace("torque_ratio_max: 1.0", "torque_ratio_max: lots"))
    with pytest.raises(ConfigError, match="torque_ratio_max"):
        load_settings(bad)
