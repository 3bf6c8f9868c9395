"""Robot configs: the bundled ones load, bad ones fail with errors naming file and field."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from humotion.errors import ConfigError, RetargetError, RobotConfigMismatch
from humotion.retarget.robot_config import load_robot_config
from humotion.retarget.robots import load_robot, robot_config_path

from rt_helpers import shared_robot


def _write(tmp_path, data) -> Path:
    p = tmp_path / "robot.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _humo20_raw():
    return yaml.safe_load(robot_config_path("humo20").read_text())


def test_bundled_config_loads_with_servo_limits(humo20):
    assert humo20.name == "humo20"
    assert set(humo20.velocity_limits().values()) == {4.8}
    assert set(humo20.velocity_limits(playback=True).values()) == {3.0}  # torque left to move the load
    assert set(humo20.acceleration_limits().values()) == {20.0}
    assert humo20.config.actuator("l_knee").force == pytest.approx(4.1)
    assert len(humo20.joint_names) == 20 and humo20.has_free_joint


@pytest.mark.parametrize("name", ["op3", "g1"])
def test_shared_robot_configs_load(name):
    robot = shared_robot(name)
    assert robot.has_free_joint
    # Menagerie's OP3 has no joint ranges: the config supplies every one.
    for j in robot.joint_names:
        assert robot.model.joint(j).limited[0], j
    if name == "g1":
        assert robot.model.nu == 0 and robot.config.actuator("left_knee_joint").kp > 0


def test_config_naming_a_body_the_mjcf_lacks_is_a_clear_error(tmp_path):
    raw = _humo20_raw()
    raw["mjcf"] = str(robot_config_path("humo20").parent / "humo20.xml")
    raw["targets"]["l_knee"]["frame"] = "l_knee_link_typo"
    path = _write(tmp_path, raw)
    with pytest.raises(RobotConfigMismatch) as e:
        load_robot("humo20", path)
    assert isinstance(e.value, RetargetError) and isinstance(e.value, ConfigError)
    assert e.value.field == "targets.l_knee.frame"
    assert str(path) in str(e.value) and "l_knee_link_typo" in str(e.value)


def test_collision_pair_with_unknown_geom_names_the_pair(tmp_path):
    raw = _humo20_raw()
    raw["mjcf"] = str(robot_config_path("humo20").parent / "humo20.xml")
    raw["collision_pairs"].append([["no_such_geom"], ["torso"]])
    with pytest.raises(RobotConfigMismatch) as e:
        load_robot("humo20", _write(tmp_path, raw))
    assert e.value.field == f"collision_pairs[{len(raw['collision_pairs']) - 1}]"


@pytest.mark.parametrize("edit, field", [
    (lambda r: r["targets"].__setitem__("l_elbw", {"frame": "x"}), "targets.l_elbw"),
    (lambda r: r["targets"]["l_wrist"].__setitem__("position_weight", -1), "targets.l_wrist.position_weight"),
    (lambda r: r["targets"]["head"].__setitem__("orientation", "sideways"), "targets.head.orientation"),
    (lambda r: r.__setitem__("velocity_limits", {"default": 0}), "velocity_limits.default"),
    (lambda r: r.__setitem__("joint_ranges", {"l_knee": [1.0, 0.0]}), "joint_ranges.l_knee"),
    (lambda r: r["feet"].pop("right"), "feet.right"),
    (lambda r: r["scale"].__setitem__("arms", "big"), "scale.arms"),
    (lambda r: r.__setitem__("actuators", {"default": {"kp": 10}}), "actuators.default.force"),
    (lambda r: r.__setitem__("colision_pairs", []), "colision_pairs"),
    (lambda r: r["playback"].__setitem__("acceleration_limits", {"default": -1}), "playback.acceleration_limits.default"),
    (lambda r: r["playback"].__setitem__("speed", 1.0), "playback.speed"),
    (lambda r: r.__setitem__("leg_reach", 1.2), "leg_reach"),
    (lambda r: r.__setitem__("leg_reach", 0.1), "leg_reach"),
    (lambda r: r.__setitem__("frame", [1, 0, 0]), "frame"),
    (lambda r: r.__setitem__("frame", [2, 0, 0, 0]), "frame"),
    (lambda r: r.__setitem__("reference_pose", {"l_knee": "bent"}), "reference_pose.l_knee"),
    (lambda r: r.__setitem__("sites", {"s": {"body": "b", "pos": [0, 0, 0], "quat": [1, 0]}}), "sites.s.quat"),
])
def test_invalid_fields_are_named(tmp_path, edit, field):
    raw = _humo20_raw()
    edit(raw)
    path = _write(tmp_path, raw)
    with pytest.raises(ConfigError) as e:
        load_robot_config(path)
    assert e.value.field == field
    assert str(path) in str(e.value)


def test_unknown_robot_and_missing_config_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="not a known robot"):
        load_robot("no_such_robot")
    xml = tmp_path / "bot.xml"
    xml.write_text((robot_config_path("humo20").parent / "humo20.xml").read_text())
    with pytest.raises(ConfigError, match="robot-config"):
        load_robot(xml)


def test_malformed_yaml_reports_the_line(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("robot: x\ntargets: [\n")
    with pytest.raises(ConfigError) as e:
        load_robot_config(p)
    assert e.value.line is not None


def test_posture_angles_are_checked_against_the_mjcf(tmp_path, humo20):
    raw = _humo20_raw()
    raw["mjcf"] = str(robot_config_path("humo20").parent / "humo20.xml")
    raw["posture"] = {"l_knee": 0.5}
    robot = load_robot("humo20", _write(tmp_path, raw))
    assert robot.posture()[robot.model.joint("l_knee").qposadr[0]] == 0.5
    raw["posture"] = {"l_knee": 3.5}
    with pytest.raises(RobotConfigMismatch) as e:
        load_robot("humo20", _write(tmp_path, raw))
    assert e.value.field == "posture.l_knee"


def test_playback_limits_naming_an_unknown_joint_are_a_clear_error(tmp_path):
    raw = _humo20_raw()
    raw["mjcf"] = str(robot_config_path("humo20").parent / raw["mjcf"])
    raw["playback"]["acceleration_limits"] = {"l_kneee": 10.0}
    with pytest.raises(RobotConfigMismatch) as e:
        load_robot("humo20", _write(tmp_path, raw))
    assert e.value.field == "playback.acceleration_limits.l_kneee"


def test_reference_pose_out_of_range_is_named(tmp_path):
    raw = _humo20_raw()
    raw["mjcf"] = str(robot_config_path("humo20").parent / raw["mjcf"])
    raw["reference_pose"] = {"l_knee": 9.0}
    with pytest.raises(RobotConfigMismatch) as e:
        load_robot("humo20", _write(tmp_path, raw))
    assert e.value.field == "reference_pose.l_knee"


def test_joint_ranges_are_radians_in_an_mjcf_that_states_degrees(tmp_path):
    """MuJoCo reads an MJCF's angles in degrees unless it says radians (dm_control's CMU suite
    humanoid does not): the config's radians set in its spec as they were made the knee's range
    [0.1, 1.0] rad read 0.1 to 1.0 degrees, and the proposal's own reference pose failed to load."""
    from test_frames import humanoid_xml

    from humotion.retarget.propose import propose_config
    from humotion.retarget.robots import load_robot

    xml = tmp_path / "bot.xml"
    xml.write_text(humanoid_xml().replace('<compiler angle="radian"/>', '<compiler angle="degree"/>')
                   .replace('range="-2 2"', 'range="-114.59 114.59"'))
    cfg = tmp_path / "bot.yaml"
    cfg.write_text(propose_config(xml) + "joint_ranges: {lknee: [0.1, 1.0]}\n")
    m = load_robot(xml, cfg).model
    assert np.allclose(m.jnt_range[m.joint("lknee").id], [0.1, 1.0])
    assert np.allclose(m.jnt_range[m.joint("rknee").id], [-2.0, 2.0], atol=1e-3)
