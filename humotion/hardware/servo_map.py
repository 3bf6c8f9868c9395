"""The servo map: which Dynamixel drives which robot joint, and within which limits.

A small YAML file (schema: ``servo_map.schema.yaml`` next to this module), validated on
load; a bad field raises :class:`~humotion.errors.ConfigError` naming the file, the line and
the field. Example::

    robot: humo20
    baudrate: 2000000
    defaults: {model: XM430-W350, max_speed: 4.0}
    joints:
      r_sho_pitch: {id: 1, direction: 1, zero_offset_ticks: 0, lower: -2.6, upper: 2.6}

Limits are radians. They must equal the robot's joint ranges (within
:data:`LIMIT_TOLERANCE_RAD`), checked on load by one function, :func:`check_limits`, against a
:class:`RobotRanges`: those of the MJCF the map names (``mjcf: humo20.xml``, relative to the
map), or, loaded with ``robot=`` (``humotion stream --config``), those of a robot config's model
(its ``joint_ranges`` applied; the map's own ``mjcf:`` is then not read). The range the plan was
retargeted and checked in is then the range that is streamed, and nothing a passed plan holds
is clamped on the way. The effective limits of a joint are the intersection of its radian
limits, the servo's Min/Max Position Limit ticks, and, when a MJCF is given
(:meth:`ServoMap.clamped_to_mjcf`), that MJCF's joint range.

A robot with no map yet: :func:`provisional_servo_map_text` writes one from its ranges (IDs 1..N
in the model's joint order), what ``stream --config --dry-run`` runs with and the example the
missing-map error shows.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import yaml

from humotion.errors import ConfigError, InputError
from humotion.fileio import read_text
from humotion.hardware import units
from humotion.hardware.control_table import MODELS, ServoModel
from humotion.yamlfile import line_index, parse_yaml

SCHEMA_PATH = Path(__file__).with_name("servo_map.schema.yaml")
ASSETS = Path(__file__).resolve().parents[1] / "assets" / "robots"
# Servo-map limits and the robot model's ranges agree within this (under one XM430 tick, 1.5 mrad).
LIMIT_TOLERANCE_RAD = 1e-3


@dataclass(frozen=True)
class JointServo:
    """One joint's servo.

    Attributes:
        joint: robot joint name (as in the MJCF / RobotMotion.joint_names).
        id: Dynamixel ID.
        model: servo model (control table, ticks per turn).
        direction: +1 or -1.
        zero_offset_ticks: calibration offset added at 0 rad.
        lower, upper: joint limits, radians.
        min_ticks, max_ticks: servo position limits, ticks.
        max_speed: cap on the commanded joint speed, rad/s.
        profile_velocity, profile_acceleration, return_delay_us: servo settings written at start.
    """

    joint: str
    id: int
    model: ServoModel
    direction: int
    zero_offset_ticks: int
    lower: float
    upper: float
    min_ticks: int = 0
    max_ticks: int = 4095
    max_speed: float = 4.0
    operating_mode: str = "position"
    profile_velocity: int = 0
    profile_acceleration: int = 0
    return_delay_us: int = 0

    @property
    def bounds(self) -> tuple[int, int]:
        """(lo, hi) ticks a goal may take (see :func:`humotion.hardware.units.tick_bounds`)."""
        return units.tick_bounds(self)

    @property
    def limits(self) -> tuple[float, float]:
        """(lower, upper) effective radian limits."""
        return units.radian_bounds(self)

    def to_ticks(self, radians: float) -> int:
        return units.radians_to_ticks(self, radians)

    def to_radians(self, ticks: int) -> float:
        return units.ticks_to_radians(self, ticks)


@dataclass(frozen=True)
class ServoMap:
    """All servos of one robot, in map order.

    Attributes:
        robot: robot name.
        servos: one :class:`JointServo` per joint.
        baudrate: bus speed, bit/s.
        control_rate_hz: default streaming rate.
        latency_timer_ms: USB adapter latency used for the status timeout.
        status_timeout_cycles: control periods after which a status packet is missing.
        approach_speed: rad/s cap while moving to the first frame.
        on_end: ``"hold"`` (keep the last goal, torque on) or ``"torque_off"``.
        path: the file it came from, if any.
        mjcf: the robot model whose joint ranges the limits agree with, if checked against one.
        config: the robot config whose model's ranges (its ``joint_ranges`` applied) the limits
            agree with, when loaded with one.
    """

    robot: str
    servos: tuple[JointServo, ...]
    baudrate: int = 2_000_000
    control_rate_hz: float = 125.0
    latency_timer_ms: float = 16.0
    status_timeout_cycles: float = 2.0
    approach_speed: float = 0.4
    on_end: str = "hold"
    path: str | None = None
    mjcf: str | None = None
    config: str | None = None

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(s.joint for s in self.servos)

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(s.id for s in self.servos)

    def __getitem__(self, joint: str) -> JointServo:
        for s in self.servos:
            if s.joint == joint:
                return s
        raise KeyError(joint)

    def by_id(self, servo_id: int) -> JointServo:
        for s in self.servos:
            if s.id == servo_id:
                return s
        raise KeyError(servo_id)

    def label(self, servo_id: int) -> str:
        """``'servo 7 (r_hip_yaw)'`` for messages."""
        try:
            return f"servo {servo_id} ({self.by_id(servo_id).joint})"
        except KeyError:
            return f"servo {servo_id}"

    def clamped_to_mjcf(self, mjcf) -> ServoMap:
        """A copy whose joint limits are also inside the MJCF joint ranges (limited hinges)."""
        return self.clamped_to(RobotRanges.of_mjcf(mjcf))

    def clamped_to(self, robot: RobotRanges) -> ServoMap:
        """A copy whose joint limits are also inside ``robot``'s ranges (limited hinges).

        Raises ConfigError if a mapped joint is not in the model, or the intersection is empty.
        """
        servos = []
        for s in self.servos:
            if s.joint not in robot.ranges:
                raise ConfigError(f"joint is not in the MJCF {robot.model}", path=self.path, field=s.joint)
            rng = robot.ranges[s.joint]
            if rng is None:
                servos.append(s)
                continue
            lo, hi = max(s.lower, rng[0]), min(s.upper, rng[1])
            if not lo < hi:
                raise ConfigError(
                    f"limits [{s.lower}, {s.upper}] do not overlap the MJCF range [{rng[0]}, {rng[1]}]",
                    path=self.path, field=s.joint,
                )
            servos.append(replace(s, lower=lo, upper=hi))
        return replace(self, servos=tuple(servos))


@dataclass(frozen=True)
class RobotRanges:
    """The joint ranges of a robot model, which a servo map's limits must equal.

    Attributes:
        ranges: {hinge joint name: (lower, upper) radians, or None where unlimited}.
        model: the MJCF they were read from (named in messages).
        config: the robot config whose ``joint_ranges`` were applied to that model, if any.
    """

    ranges: dict
    model: str
    config: str | None = None

    @classmethod
    def of_mjcf(cls, mjcf) -> RobotRanges:
        """The ranges written in a MJCF file (raises ConfigError if it does not load)."""
        return cls(mjcf_joint_ranges(str(mjcf)), str(mjcf))

    @classmethod
    def of_robot(cls, robot) -> RobotRanges:
        """The ranges a retarget :class:`~humotion.retarget.robots.Robot` plans and checks in:
        its compiled model, the config's ``joint_ranges`` applied."""
        config = robot.config.path
        return cls(model_joint_ranges(robot.model), str(robot.mjcf), None if config is None else str(config))

    @property
    def source(self) -> str:
        """What the ranges are, for messages: the MJCF, and the config that set them."""
        return self.model if self.config is None else f"{self.model} (as the robot config {self.config} loads it)"

    @property
    def remedy(self) -> str:
        """What to change where the map disagrees (besides the map itself)."""
        return "change the model" if self.config is None else "change the config's joint_ranges"


@lru_cache(maxsize=8)
def mjcf_joint_ranges(mjcf: str) -> dict[str, tuple[float, float] | None]:
    """{hinge joint name: (lo, hi) radians, or None if unlimited} of a MJCF file."""
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_path(mjcf)
    except (ValueError, FileNotFoundError) as e:
        raise ConfigError(f"cannot load MJCF ({e})", path=mjcf) from None
    return model_joint_ranges(model)


def model_joint_ranges(model) -> dict[str, tuple[float, float] | None]:
    """{hinge joint name: (lo, hi) radians, or None if unlimited} of a compiled ``mujoco.MjModel``."""
    import mujoco

    out = {}
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
        limited = bool(model.jnt_limited[j])
        out[name] = tuple(float(x) for x in model.jnt_range[j]) if limited else None
    return out


# -- loading and validation ----------------------------------------------------------------

@lru_cache(maxsize=1)
def _schema() -> dict:
    with open(SCHEMA_PATH) as f:
        return yaml.safe_load(f)


def default_servo_map_path(robot: str = "humo20") -> Path:
    return ASSETS / robot / "servo_map.yaml"


def servo_map_beside(config) -> Path:
    """Where the servo map of a robot config lives by default: ``servo_map.yaml`` beside it."""
    return Path(config).with_name("servo_map.yaml")


def load_servo_map(path=None, *, mjcf=None, robot: RobotRanges | None = None) -> ServoMap:
    """Load and validate a servo map YAML (default: the bundled humo20 map).

    With ``robot``, the limits must equal those ranges (instead of the map's own ``mjcf:``);
    with ``mjcf``, the joint limits are also clamped to that MJCF's joint ranges.
    """
    path = Path(path) if path is not None else default_servo_map_path()
    if not path.exists():
        raise ConfigError("no such servo map", path=path)
    try:
        text = read_text(path)  # a regular UTF-8 file of bounded size: never /dev/zero or a pipe
    except InputError as e:
        raise ConfigError(e.reason, path=path, line=e.line) from None
    smap = parse_servo_map(text, path=path, robot=robot)
    return smap.clamped_to_mjcf(mjcf) if mjcf is not None else smap


def parse_servo_map(text: str, *, path=None, robot: RobotRanges | None = None) -> ServoMap:
    """Validate servo-map YAML ``text``; errors name ``path``, the line and the field.

    The limits are checked against ``robot`` if given, else against the MJCF the map names
    (``mjcf:``, relative to ``path``), else not at all (a map without a robot model).
    """
    data = parse_yaml(text, path=path)
    if not isinstance(data, dict):
        raise ConfigError("a servo map must be a YAML mapping", path=path)
    lines = line_index(data)
    schema = _schema()

    def fail(msg, key):
        raise ConfigError(msg, path=path, line=lines.get(key), field=".".join(key) if key else None)

    top = _check_fields(data, schema["top"], (), fail, lines)
    defaults = top["defaults"]
    if not isinstance(defaults, dict):
        fail("must be a mapping of joint fields", ("defaults",))
    for k in defaults:
        if k not in schema["joint"] or schema["joint"][k].get("required"):
            fail("not a field that can have a default", ("defaults", k))
    _check_fields(defaults, {k: schema["joint"][k] for k in defaults}, ("defaults",), fail, lines)
    joints = top["joints"]
    if not isinstance(joints, dict) or not joints:
        fail("must map joint names to servo fields", ("joints",))
    servos, seen_ids = [], {}
    for name, fields in joints.items():
        key = ("joints", str(name))
        if not isinstance(fields, dict):
            fail("must be a mapping of servo fields", key)
        merged = {**defaults, **fields}
        for k in defaults:
            lines.setdefault(key + (k,), lines.get(("defaults", k)))
        v = _check_fields(merged, schema["joint"], key, fail, lines)
        if v["id"] in seen_ids:
            fail(f"ID {v['id']} is already used by joint {seen_ids[v['id']]}", key + ("id",))
        seen_ids[v["id"]] = name
        if not v["lower"] < v["upper"]:
            fail(f"lower {v['lower']} must be below upper {v['upper']}", key + ("lower",))
        if not v["min_ticks"] < v["max_ticks"]:
            fail(f"min_ticks {v['min_ticks']} must be below max_ticks {v['max_ticks']}", key + ("min_ticks",))
        servo = JointServo(joint=str(name), model=MODELS[v.pop("model")], **v)
        lo, hi = servo.bounds
        if lo >= hi:
            fail("limits and zero offset leave no reachable ticks inside min_ticks..max_ticks", key)
        servos.append(servo)
    if robot is None and top["mjcf"] is not None:
        mjcf = str((Path(path).parent if path is not None else Path.cwd()) / top["mjcf"])
        try:
            robot = RobotRanges.of_mjcf(mjcf)
        except ConfigError as e:
            fail(f"cannot load the robot model {mjcf}: {e.reason}", ("mjcf",))
    if robot is not None:
        check_limits(servos, robot, fail)
    return ServoMap(
        robot=top["robot"], servos=tuple(servos), baudrate=top["baudrate"],
        control_rate_hz=top["control_rate_hz"], latency_timer_ms=top["latency_timer_ms"],
        status_timeout_cycles=top["status_timeout_cycles"], approach_speed=top["approach_speed"], on_end=top["on_end"],
        path=None if path is None else str(path), mjcf=None if robot is None else robot.model,
        config=None if robot is None else robot.config,
    )


def check_limits(servos, robot: RobotRanges, fail) -> None:
    """Every servo's joint is a limited hinge of ``robot`` whose range equals its lower and
    upper (within :data:`LIMIT_TOLERANCE_RAD`); else ``fail(message, key)``, key the map's
    field path, e.g. ``("joints", "r_el", "upper")``."""
    for s in servos:
        key = ("joints", s.joint)
        if s.joint not in robot.ranges:
            fail(f"{s.joint} is not a hinge joint of the robot model {robot.source}", key)
        rng = robot.ranges[s.joint]
        if rng is None:
            fail(f"the robot model {robot.source} gives {s.joint} no range to agree with (set limited and range)", key)
        for name, mine, theirs in (("lower", s.lower, rng[0]), ("upper", s.upper, rng[1])):
            if abs(mine - theirs) > LIMIT_TOLERANCE_RAD:
                fail(f"{name} {mine:g} disagrees with the robot model: {robot.source} joint {s.joint} has "
                     f"range=\"{rng[0]:g} {rng[1]:g}\" (set {name}: {theirs:g}, or {robot.remedy})",
                     key + (name,))


def provisional_servo_map_text(robot_name: str, robot: RobotRanges) -> tuple[str, list[str]]:
    """A servo map for a robot that has none: (YAML text, joints left out). Every limited
    hinge whose range a position-mode servo can turn through (within +-pi) gets IDs 1..N in the
    model's joint order, the XM430-W350 defaults and its range as limits; unlimited or wider
    joints are left out. The IDs, directions and offsets are placeholders for the real robot's."""
    limit = _schema()["joint"]["upper"]["max"]
    lines, left_out = [], []
    for joint, rng in robot.ranges.items():
        if rng is None or not (-limit <= rng[0] < rng[1] <= limit):
            left_out.append(joint)
            continue
        lines.append(f"  {_yaml_key(joint)}: {{id: {len(lines) + 1}, lower: {rng[0]!r}, upper: {rng[1]!r}}}")
    if not lines:
        raise ConfigError(f"no joint of robot `{robot_name}` has a range a position servo can turn through "
                          f"(a limited hinge within +-{limit}): nothing to map", path=robot.config or robot.model)
    header = (f"# Provisional servo map of {robot_name}: IDs in the model's joint order, limits = the joint\n"
              f"# ranges of {robot.source}.\n"
              "# Set each joint's id, direction and zero_offset_ticks for the real robot before streaming.\n")
    return header + f"robot: {_yaml_key(robot_name)}\njoints:\n" + "\n".join(lines) + "\n", left_out


def _yaml_key(name: str) -> str:
    """``name`` as a YAML scalar: plain where that reads back as the same string, else quoted."""
    plain = re.fullmatch(r"[A-Za-z_][\w.-]*", name) and yaml.safe_load(name) == name  # not `true`, `null`, `on`
    return name if plain else json.dumps(name)


_TYPES = {"str": str, "int": int, "float": float, "map": dict}


def _check_fields(data: dict, spec: dict, key: tuple, fail, lines) -> dict:
    for k in data:
        if k not in spec:
            fail(f"unknown field (expected one of: {', '.join(spec)})", key + (k,))
    out = {}
    for name, rule in spec.items():
        k = key + (name,)
        if name not in data:
            if rule.get("required"):
                lines.setdefault(k, lines.get(key) if key else None)  # point at the mapping that lacks it
                fail("required field is missing", k)
            out[name] = rule.get("default")
            continue
        value = data[name]
        want = rule["type"]
        if want == "float" and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, _TYPES[want]):
            fail(f"must be {want}, got {value!r}", k)
        if want == "float" and not math.isfinite(value):
            fail(f"must be finite, got {value!r}", k)
        if "choices" in rule and value not in rule["choices"]:
            fail(f"must be one of {rule['choices']}, got {value!r}", k)
        if "min" in rule and value < rule["min"]:
            fail(f"must be >= {rule['min']}, got {value!r}", k)
        if "max" in rule and value > rule["max"]:
            fail(f"must be <= {rule['max']}, got {value!r}", k)
        out[name] = value
    return out
