"""Servo map YAML: the bundled humo20 map, validation errors naming file, line and field; the
one range check, against a MJCF or a robot config's model; the provisional map of a robot
without one."""

import os
from pathlib import Path

import pytest

from humotion.errors import ConfigError
from humotion.hardware.servo_map import (
    RobotRanges,
    default_servo_map_path,
    load_servo_map,
    mjcf_joint_ranges,
    parse_servo_map,
    provisional_servo_map_text,
)

OP3_IDS = {
    "r_sho_pitch": 1, "l_sho_pitch": 2, "r_sho_roll": 3, "l_sho_roll": 4, "r_el": 5, "l_el": 6,
    "r_hip_yaw": 7, "l_hip_yaw": 8, "r_hip_roll": 9, "l_hip_roll": 10, "r_hip_pitch": 11, "l_hip_pitch": 12,
    "r_knee": 13, "l_knee": 14, "r_ank_pitch": 15, "l_ank_pitch": 16, "r_ank_roll": 17, "l_ank_roll": 18,
    "head_pan": 19, "head_tilt": 20,
}
HUMO20_XML = default_servo_map_path().with_name("humo20.xml")

GOOD = """\
robot: test
defaults: {max_speed: 2.0}
joints:
  a: {id: 1, lower: -1.0, upper: 1.0}
  b: {id: 2, lower: -0.5, upper: 0.5, direction: -1}
"""


def test_bundled_map_follows_the_op3_id_table(servo_map):
    assert {s.joint: s.id for s in servo_map.servos} == OP3_IDS
    assert servo_map.baudrate == 2_000_000 and servo_map.control_rate_hz == 125
    assert servo_map.on_end == "hold"  # a standing robot keeps its final pose
    for s in servo_map.servos:
        lo, hi = s.limits
        assert -3.1 < lo <= 0.0 <= hi < 3.1  # 0 rad is reachable
        assert s.model.name == "XM430-W350"


def test_bundled_map_limits_are_the_robot_models_ranges(servo_map):
    # One source of truth: the plan is retargeted and checked in the MJCF ranges, so the map
    # must stream exactly those (its old limits, 0.05-0.2 rad inside, clamped passed plans).
    from humotion.hardware.servo_map import mjcf_joint_ranges

    assert servo_map.mjcf == str(HUMO20_XML)
    ranges = mjcf_joint_ranges(str(HUMO20_XML))
    for s in servo_map.servos:
        assert (s.lower, s.upper) == pytest.approx(ranges[s.joint], abs=1e-9), s.joint


def _map_with_model(tmp_path, limits="lower: -0.2, upper: 0.2", joint="a"):
    (tmp_path / "robot.xml").write_text(
        '<mujoco><compiler angle="radian"/><worldbody><body><joint name="a" range="-0.2 0.2"/>'
        '<geom size="0.1"/></body><body><joint name="free" limited="false"/><geom size="0.1"/></body>'
        "</worldbody></mujoco>")
    path = tmp_path / "map.yaml"
    path.write_text(f"robot: test\nmjcf: robot.xml\njoints:\n  {joint}: {{id: 1, {limits}}}\n")
    return path


def test_limits_that_disagree_with_the_robot_model_are_refused_on_load(tmp_path):
    assert load_servo_map(_map_with_model(tmp_path)).mjcf == str(tmp_path / "robot.xml")
    assert load_servo_map(_map_with_model(tmp_path, "lower: -0.2004, upper: 0.2")).mjcf  # within 1 mrad
    with pytest.raises(ConfigError) as e:
        load_servo_map(_map_with_model(tmp_path, "lower: -0.2, upper: 0.15"))
    assert e.value.path == str(tmp_path / "map.yaml") and e.value.line == 4 and e.value.field == "joints.a.upper"
    assert "robot.xml joint a has range=\"-0.2 0.2\"" in str(e.value) and "set upper: 0.2" in str(e.value)
    with pytest.raises(ConfigError, match="not a hinge joint of the robot model") as e:
        load_servo_map(_map_with_model(tmp_path, joint="b"))
    assert e.value.field == "joints.b"
    with pytest.raises(ConfigError, match="no range to agree with") as e:
        load_servo_map(_map_with_model(tmp_path, joint="free"))
    bad = tmp_path / "map.yaml"
    bad.write_text(bad.read_text().replace("robot.xml", "nope.xml"))
    with pytest.raises(ConfigError, match="cannot load the robot model") as e:
        load_servo_map(bad)
    assert e.value.field == "mjcf" and e.value.line == 2


def test_defaults_apply_and_joint_fields_override():
    m = parse_servo_map(GOOD)
    assert m["a"].max_speed == 2.0 and m["b"].direction == -1 and m["a"].direction == 1
    assert m.joints == ("a", "b") and m.label(2) == "servo 2 (b)"


@pytest.mark.parametrize(
    "text, line, field, words",
    [
        (GOOD.replace("id: 2,", "id: 1,"), 5, "joints.b.id", "already used by joint a"),
        (GOOD.replace("lower: -0.5", "lower: 0.7"), 5, "joints.b.lower", "must be below upper"),
        (GOOD.replace("direction: -1", "direction: 2"), 5, "joints.b.direction", "one of [1, -1]"),
        (GOOD.replace("direction: -1", "dirction: -1"), 5, "joints.b.dirction", "unknown field"),
        (GOOD.replace("{max_speed: 2.0}", "{max_speed: fast}"), 2, "defaults.max_speed", "must be float"),
        (GOOD.replace("id: 1, ", ""), 4, "joints.a.id", "required field is missing"),
        (GOOD.replace("robot: test\n", ""), None, "robot", "required field is missing"),
        (GOOD + "baudrate: 12345\n", 6, "baudrate", "must be one of"),
        (GOOD.replace("upper: 1.0", "upper: 4.0"), 4, "joints.a.upper", "must be <= 3.1416"),
    ],
)
def test_bad_fields_name_file_line_and_field(text, line, field, words):
    with pytest.raises(ConfigError) as e:
        parse_servo_map(text, path="map.yaml")
    assert e.value.path == "map.yaml" and e.value.field == field and e.value.line == line
    assert words in str(e.value) and str(e.value).startswith("map.yaml")


def test_not_yaml_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not valid YAML"):
        parse_servo_map("joints: [", path="x.yaml")
    with pytest.raises(ConfigError, match="no such servo map"):
        load_servo_map(tmp_path / "nope.yaml")


def test_offset_that_leaves_no_ticks_is_rejected():
    text = GOOD.replace("{id: 1, lower: -1.0, upper: 1.0}", "{id: 1, lower: 0.5, upper: 1.0, max_ticks: 2100}")
    with pytest.raises(ConfigError, match="no reachable ticks"):
        parse_servo_map(text)


@pytest.mark.skipif(not HUMO20_XML.exists(), reason="humo20.xml (robot MJCF) not in the repo yet")
def test_limits_clamp_to_the_mjcf_ranges(servo_map):
    import mujoco

    clamped = load_servo_map(mjcf=HUMO20_XML)
    model = mujoco.MjModel.from_xml_path(str(HUMO20_XML))
    for s, c in zip(servo_map.servos, clamped.servos):
        lo, hi = model.joint(s.joint).range
        assert c.lower >= max(s.lower, lo) - 1e-12 and c.upper <= min(s.upper, hi) + 1e-12
        assert c.limits[0] >= lo - 1e-9 and c.limits[1] <= hi + 1e-9


def test_mjcf_without_a_mapped_joint_is_a_config_error(tmp_path):
    xml = tmp_path / "one.xml"
    xml.write_text('<mujoco><compiler angle="radian"/><worldbody><body><joint name="a" range="-0.2 0.2"/><geom size="0.1"/>'
                   "</body></worldbody></mujoco>")
    m = parse_servo_map(GOOD, path="map.yaml")
    with pytest.raises(ConfigError, match="not in the MJCF") as e:
        m.clamped_to_mjcf(xml)
    assert e.value.field == "b"
    m2 = parse_servo_map(GOOD.replace("  b: {id: 2, lower: -0.5, upper: 0.5, direction: -1}\n", ""))
    assert m2.clamped_to_mjcf(xml)["a"].upper == pytest.approx(0.2)


def test_schema_file_sits_next_to_the_loader():
    from humotion.hardware import servo_map

    assert Path(servo_map.SCHEMA_PATH).exists()


def test_the_ranges_given_replace_the_maps_own_mjcf_in_the_one_check(tmp_path):
    # robot= (stream --config): the map is checked against a robot config's model, its mjcf:
    # not read (nope.xml here); the message names the map's line and field and the config.
    path = tmp_path / "map.yaml"
    path.write_text("robot: test\nmjcf: nope.xml\njoints:\n  a: {id: 1, lower: -0.2, upper: 0.2}\n")
    agree = RobotRanges({"a": (-0.2, 0.2)}, "robot.xml", "retarget.yaml")
    smap = load_servo_map(path, robot=agree)
    assert smap["a"].limits == pytest.approx((-0.2, 0.2), abs=2e-3)
    assert smap.config == "retarget.yaml" and smap.mjcf == "robot.xml"
    narrower = RobotRanges({"a": (-0.2, 0.1)}, "robot.xml", "retarget.yaml")
    with pytest.raises(ConfigError) as e:
        load_servo_map(path, robot=narrower)
    assert e.value.path == str(path) and e.value.line == 4 and e.value.field == "joints.a.upper"
    assert "as the robot config retarget.yaml loads it" in str(e.value)
    assert "set upper: 0.1, or change the config's joint_ranges" in str(e.value)
    with pytest.raises(ConfigError, match="not a hinge joint") as e:
        load_servo_map(path, robot=RobotRanges({"b": (-1.0, 1.0)}, "robot.xml", "retarget.yaml"))
    assert e.value.field == "joints.a"
    with pytest.raises(ConfigError, match="cannot load the robot model"):
        load_servo_map(path)  # without robot=, its own mjcf: is the source, and it is absent


def test_a_robots_ranges_are_its_configs_model(servo_map):
    from humotion.retarget.robots import load_robot, robot_config_path

    ranges = RobotRanges.of_robot(load_robot("humo20"))
    assert ranges.ranges == mjcf_joint_ranges(str(HUMO20_XML))
    assert ranges.model == str(HUMO20_XML) and ranges.config == str(robot_config_path("humo20"))
    assert load_servo_map(robot=ranges).joints == servo_map.joints  # the bundled map agrees


def test_the_mjcf_clamp_uses_the_same_ranges(tmp_path):
    m = parse_servo_map(GOOD)
    clamped = m.clamped_to(RobotRanges({"a": (-0.3, 2.0), "b": None}, "robot.xml"))
    assert (clamped["a"].lower, clamped["a"].upper) == (-0.3, 1.0) and clamped["b"].upper == 0.5
    with pytest.raises(ConfigError, match="do not overlap") as e:
        m.clamped_to(RobotRanges({"a": (2.0, 3.0), "b": None}, "robot.xml"))
    assert e.value.field == "a"


def test_a_provisional_map_maps_every_joint_a_servo_can_turn_through():
    ranges = RobotRanges({"neck": (-1.5, 1.5), "wheel": None, "spin": (-6.0, 6.0), "r el": (0.0, 2.4),
                          "on": (-0.1, 0.1)}, "robot.xml")
    text, left_out = provisional_servo_map_text("my bot", ranges)
    assert left_out == ["wheel", "spin"]
    smap = parse_servo_map(text, robot=ranges)  # reads back (odd names quoted), and agrees with the ranges
    assert smap.robot == "my bot" and smap.joints == ("neck", "r el", "on") and smap.ids == (1, 2, 3)
    assert smap["r el"].upper == 2.4 and text.startswith("# Provisional servo map of my bot")
    with pytest.raises(ConfigError, match="nothing to map"):
        provisional_servo_map_text("bot", RobotRanges({"wheel": None}, "robot.xml"))


def test_a_servo_map_that_is_not_a_regular_file_is_refused_unread(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        load_servo_map(tmp_path)
    fifo = tmp_path / "map.yaml"
    os.mkfifo(fifo)  # read, it would block: the check must come before any read
    with pytest.raises(ConfigError, match="not a regular file") as e:
        load_servo_map(fifo)
    assert e.value.path == str(fifo)
