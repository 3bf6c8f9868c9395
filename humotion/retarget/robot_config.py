"""Robot retarget configuration: a small YAML file per robot, validated on load.

A config says which robot frame (site or body) follows which canonical human joint, how hard
(position / orientation weights), how the human limbs are scaled to the robot, which geoms
are the feet, which geom pairs must never collide, the joint ranges and speed limits the IK
must respect, and the position actuators the physics check adds to an MJCF that has none.

Example (``humotion/assets/robots/humo20/retarget.yaml`` is a complete one)::

    robot: humo20
    mjcf: humo20.xml                  # relative to the YAML file (or absolute)
    root_body: body_link
    posture_keyframe: stand
    targets:                          # canonical human joint -> robot frame
      pelvis: {frame: body_link, position_weight: 1.0, orientation_weight: 1.0, orientation: pelvis}
      l_wrist: {frame: l_hand, position_weight: 2.0}
      l_ankle: {frame: l_ank_roll_link, position_weight: 0.0}   # weight 0: used for scaling only
    feet:
      left: {frame: l_foot, ankle: l_ankle, toe: l_toe, geoms: [l_foot_long, l_foot_wide]}
    scale: {torso: auto, arms: auto, legs: auto, head: auto}
    velocity_limits: {default: 4.8}
    playback:                         # optional: limits for motions the robot will play
      velocity_limits: {default: 3.0}
      acceleration_limits: {default: 20.0}
    collision_pairs:
      - [[l_thigh, l_shin], [r_thigh, r_shin]]

Optional ``frame: [w, x, y, z]`` turns a y-up or backwards MJCF z-up, +x forward (world <-
model, applied by :mod:`humotion.retarget.robots`); ``reference_pose: {joint: angle}`` is the
standing pose of a model whose zero pose does not stand; ``sites`` take an optional ``quat``.

Units: metres, radians, seconds. Errors name the file and the field (``targets.l_wrist.frame``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


from humotion.errors import ConfigError
from humotion.motion.canonical import CANONICAL_JOINTS
from humotion.yamlfile import load_yaml

ORIENTATION_KINDS = ("pelvis", "trunk", "torso", "head", "hand")
FRAME_TYPES = ("site", "body", "geom")
LIMBS = ("torso", "head", "arms", "legs")


@dataclass(frozen=True)
class TargetSpec:
    """One robot frame following one canonical human joint.

    Attributes:
        joint: canonical human joint name.
        frame: robot site/body/geom name.
        frame_type: "site", "body" or "geom" (resolved against the MJCF when not given).
        position_weight: cost on the position error (1/m); 0 = used for scaling only.
        orientation_weight: cost on the orientation error (1/rad).
        orientation: which joint-triplet rule gives the orientation target (see ORIENTATION_KINDS).
    """

    joint: str
    frame: str
    frame_type: str | None = None
    position_weight: float = 1.0
    orientation_weight: float = 0.0
    orientation: str | None = None


@dataclass(frozen=True)
class FootSpec:
    """A robot foot: the frame pinned while the human foot is in contact, its geoms.

    Attributes:
        side: "left" or "right".
        frame: robot site/body at the sole centre (pinned to z = 0 in contact).
        ankle, toe: canonical human joints that give the foot position and heading.
        geoms: robot collision geoms of the foot (kept above the floor, checked for sliding).
    """

    side: str
    frame: str
    ankle: str
    toe: str
    geoms: tuple[str, ...]
    frame_type: str | None = None
    position_weight: float = 5.0
    orientation_weight: float = 2.0


@dataclass(frozen=True)
class ActuatorSpec:
    """A position servo: proportional gain kp (N m/rad), joint damping (N m s/rad), force limit (N m)."""

    kp: float
    damping: float
    force: float


@dataclass(frozen=True)
class RobotConfig:
    """A validated robot retarget config (see the module docstring for the YAML layout)."""

    name: str
    mjcf: Path
    root_body: str
    targets: tuple[TargetSpec, ...]
    feet: tuple[FootSpec, ...]
    scale: dict = field(default_factory=dict)
    leg_reach: float = 1.0
    posture_weight: float = 0.02
    posture_keyframe: str | None = None
    posture: dict = field(default_factory=dict)
    frame: tuple | None = None
    reference_pose: dict = field(default_factory=dict)
    joint_ranges: dict = field(default_factory=dict)
    sites: dict = field(default_factory=dict)
    velocity_limits: dict = field(default_factory=dict)
    playback_velocity_limits: dict = field(default_factory=dict)
    playback_acceleration_limits: dict = field(default_factory=dict)
    collision_pairs: tuple = ()
    actuators_default: ActuatorSpec | None = None
    actuators: dict = field(default_factory=dict)
    contact_height: float = 0.05
    contact_speed: float = 0.6
    ik_damping: float = 1e-3
    collision_distance: float = 0.04
    collision_margin: float = 0.01
    path: Path | None = None

    def target(self, joint: str) -> TargetSpec | None:
        for t in self.targets:
            if t.joint == joint:
                return t
        return None

    def velocity_limit(self, joint: str, playback: bool = False) -> float | None:
        """Speed limit of hinge ``joint`` in rad/s (the per-joint value, else ``default``); with
        ``playback``, the ``playback:`` section's where it gives one."""
        v = _lookup(self.playback_velocity_limits, joint) if playback else None
        return v if v is not None else _lookup(self.velocity_limits, joint)

    def acceleration_limit(self, joint: str) -> float | None:
        """The ``playback:`` acceleration limit of hinge ``joint`` in rad/s^2, or None."""
        return _lookup(self.playback_acceleration_limits, joint)

    def actuator(self, joint: str) -> ActuatorSpec | None:
        """Servo model of ``joint`` (the per-joint entry, else the default), None when unset."""
        return self.actuators.get(joint, self.actuators_default)


# -- loading -----------------------------------------------------------------------------------

_TOP_KEYS = {
    "robot", "mjcf", "root_body", "targets", "feet", "scale", "leg_reach", "posture_weight", "posture_keyframe",
    "joint_ranges", "velocity_limits", "playback", "collision_pairs", "actuators", "contact", "ik", "sites", "posture",
    "frame", "reference_pose",
}


def load_robot_config(path) -> RobotConfig:
    """Read and validate a robot config YAML.

    Raises:
        ConfigError: naming the file and the field at fault.
    """
    path = Path(path)
    return parse_robot_config(load_yaml(path), path=path)


def parse_robot_config(raw, *, path=None) -> RobotConfig:
    """Validate an already-parsed config mapping (``path`` is used in messages and for ``mjcf``)."""
    v = _Validator(path)
    if not isinstance(raw, dict):
        v.fail("the config must be a mapping", None)
    unknown = set(raw) - _TOP_KEYS
    if unknown:
        v.fail(f"unknown key; known: {', '.join(sorted(_TOP_KEYS))}", sorted(unknown)[0])
    name = v.string(raw, "robot")
    mjcf = Path(v.string(raw, "mjcf"))
    if not mjcf.is_absolute() and path is not None:
        mjcf = (Path(path).parent / mjcf).resolve()
    root_body = v.string(raw, "root_body")

    targets_raw = v.mapping(raw, "targets")
    targets = []
    for joint, spec in targets_raw.items():
        f = f"targets.{joint}"
        if joint not in CANONICAL_JOINTS:
            v.fail(f"not a canonical joint; known: {', '.join(CANONICAL_JOINTS)}", f)
        if not isinstance(spec, dict):
            v.fail("must be a mapping with at least `frame`", f)
        v.keys(spec, {"frame", "type", "position_weight", "orientation_weight", "orientation"}, f)
        orientation = spec.get("orientation")
        if orientation is not None and orientation not in ORIENTATION_KINDS:
            v.fail(f"unknown orientation rule; known: {', '.join(ORIENTATION_KINDS)}", f + ".orientation")
        targets.append(TargetSpec(
            joint=joint,
            frame=v.string(spec, "frame", f),
            frame_type=v.frame_type(spec, f),
            position_weight=v.number(spec, "position_weight", f, default=1.0, minimum=0.0),
            orientation_weight=v.number(spec, "orientation_weight", f, default=0.0, minimum=0.0),
            orientation=orientation,
        ))
    if not any(t.joint == "pelvis" for t in targets):
        v.fail("must map the canonical `pelvis` (the root) to the root body", "targets.pelvis")
    mapped = {t.joint for t in targets}
    for side, spec in (raw.get("feet") or {}).items():
        if isinstance(spec, dict) and spec.get("ankle") is not None and spec.get("ankle") not in mapped:
            v.fail("the foot's ankle joint must also be mapped in `targets` (weight 0 is fine)", f"feet.{side}.ankle")
    for t in targets:
        if t.orientation_weight > 0 and t.orientation is None:
            v.fail("orientation_weight > 0 needs an `orientation` rule", f"targets.{t.joint}.orientation")

    feet_raw = v.mapping(raw, "feet")
    feet = []
    for side in ("left", "right"):
        f = f"feet.{side}"
        spec = feet_raw.get(side)
        if not isinstance(spec, dict):
            v.fail("missing foot (need `left` and `right`)", f)
        v.keys(spec, {"frame", "type", "ankle", "toe", "geoms", "position_weight", "orientation_weight"}, f)
        for key in ("ankle", "toe"):
            if spec.get(key) not in CANONICAL_JOINTS:
                v.fail("must be a canonical joint", f"{f}.{key}")
        geoms = spec.get("geoms")
        if not (isinstance(geoms, list) and geoms and all(isinstance(g, str) for g in geoms)):
            v.fail("must be a non-empty list of geom names", f + ".geoms")
        feet.append(FootSpec(
            side=side,
            frame=v.string(spec, "frame", f),
            frame_type=v.frame_type(spec, f),
            ankle=spec["ankle"],
            toe=spec["toe"],
            geoms=tuple(geoms),
            position_weight=v.number(spec, "position_weight", f, default=5.0, minimum=0.0),
            orientation_weight=v.number(spec, "orientation_weight", f, default=2.0, minimum=0.0),
        ))

    scale_raw = raw.get("scale") or {}
    if not isinstance(scale_raw, dict):
        v.fail("must be a mapping limb -> auto | number", "scale")
    scale = {}
    for limb in LIMBS:
        s = scale_raw.get(limb, "auto")
        if s != "auto" and not (isinstance(s, (int, float)) and not isinstance(s, bool) and s > 0):
            v.fail("must be `auto` or a positive number", f"scale.{limb}")
        scale[limb] = s
    bad = set(scale_raw) - set(LIMBS)
    if bad:
        v.fail(f"unknown limb; known: {', '.join(LIMBS)}", f"scale.{sorted(bad)[0]}")
    leg_reach = v.number(raw, "leg_reach", None, default=1.0, minimum=0.5)
    if leg_reach > 1.0:
        v.fail("must be at most 1 (a fraction of the robot's leg length)", "leg_reach")

    joint_ranges = {}
    for joint, rng in (raw.get("joint_ranges") or {}).items():
        f = f"joint_ranges.{joint}"
        if not (isinstance(rng, list) and len(rng) == 2 and all(_is_number(x) for x in rng) and rng[0] < rng[1]):
            v.fail("must be [lower, upper] in radians with lower < upper", f)
        joint_ranges[joint] = (float(rng[0]), float(rng[1]))

    posture = _angles(v, raw, "posture")
    reference_pose = _angles(v, raw, "reference_pose")
    frame = raw.get("frame")
    if frame is not None:
        if not (isinstance(frame, list) and len(frame) == 4 and all(_is_number(x) for x in frame)
                and abs(sum(x * x for x in frame) ** 0.5 - 1.0) < 1e-3):
            v.fail("must be a unit quaternion [w, x, y, z] (world <- model)", "frame")
        frame = tuple(float(x) for x in frame)

    sites = {}
    for site, spec in (raw.get("sites") or {}).items():
        f = f"sites.{site}"
        v.keys(spec, {"body", "pos", "quat"}, f)
        pos = spec.get("pos")
        if not (isinstance(pos, list) and len(pos) == 3 and all(_is_number(x) for x in pos)):
            v.fail("must be [x, y, z] in metres", f + ".pos")
        quat = spec.get("quat", [1.0, 0.0, 0.0, 0.0])
        if not (isinstance(quat, list) and len(quat) == 4 and all(_is_number(x) for x in quat)
                and sum(x * x for x in quat) > 1e-12):
            v.fail("must be a quaternion [w, x, y, z] (body frame)", f + ".quat")
        sites[site] = (v.string(spec, "body", f), tuple(float(x) for x in pos), tuple(float(x) for x in quat))

    velocity_limits = _per_joint_limits(v, raw, "velocity_limits", "a positive speed in rad/s")
    playback = raw.get("playback") or {}
    v.keys(playback, {"velocity_limits", "acceleration_limits"}, "playback")
    playback_velocity = _per_joint_limits(v, playback, "velocity_limits", "a positive speed in rad/s", "playback.")
    playback_acceleration = _per_joint_limits(v, playback, "acceleration_limits", "a positive acceleration in rad/s^2",
                                              "playback.")

    pairs = []
    for i, pair in enumerate(raw.get("collision_pairs") or []):
        f = f"collision_pairs[{i}]"
        if not (isinstance(pair, list) and len(pair) == 2 and all(
                isinstance(g, list) and g and all(isinstance(n, str) for n in g) for g in pair)):
            v.fail("must be [[geom, ...], [geom, ...]]", f)
        pairs.append((tuple(pair[0]), tuple(pair[1])))

    act_raw = raw.get("actuators") or {}
    if not isinstance(act_raw, dict):
        v.fail("must be a mapping", "actuators")
    v.keys(act_raw, {"default", "joints"}, "actuators")
    default_act = v.actuator(act_raw["default"], "actuators.default") if "default" in act_raw else None
    actuators = {j: v.actuator(a, f"actuators.joints.{j}") for j, a in (act_raw.get("joints") or {}).items()}

    contact = raw.get("contact") or {}
    v.keys(contact, {"height", "speed"}, "contact")
    ik = raw.get("ik") or {}
    v.keys(ik, {"damping", "collision_distance", "collision_margin"}, "ik")
    return RobotConfig(
        name=name,
        mjcf=mjcf,
        root_body=root_body,
        targets=tuple(targets),
        feet=tuple(feet),
        scale=scale,
        leg_reach=leg_reach,
        posture_weight=v.number(raw, "posture_weight", None, default=0.02, minimum=0.0),
        posture_keyframe=raw.get("posture_keyframe"),
        posture=posture,
        frame=frame,
        reference_pose=reference_pose,
        joint_ranges=joint_ranges,
        sites=sites,
        velocity_limits=velocity_limits,
        playback_velocity_limits=playback_velocity,
        playback_acceleration_limits=playback_acceleration,
        collision_pairs=tuple(pairs),
        actuators_default=default_act,
        actuators=actuators,
        contact_height=v.number(contact, "height", "contact", default=0.05, minimum=1e-4),
        contact_speed=v.number(contact, "speed", "contact", default=0.6, minimum=1e-4),
        ik_damping=v.number(ik, "damping", "ik", default=1e-3, minimum=0.0),
        collision_distance=v.number(ik, "collision_distance", "ik", default=0.04, minimum=0.001),
        collision_margin=v.number(ik, "collision_margin", "ik", default=0.01, minimum=0.0),
        path=None if path is None else Path(path),
    )


def _angles(v, raw: dict, key: str) -> dict[str, float]:
    """``{joint: angle}`` (radians) from a ``key: {joint: number}`` mapping."""
    section = raw.get(key) or {}
    if not isinstance(section, dict):
        v.fail("must be a mapping joint -> angle in radians", key)
    out = {}
    for joint, angle in section.items():
        if not _is_number(angle):
            v.fail("must be an angle in radians", f"{key}.{joint}")
        out[joint] = float(angle)
    return out


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


class _Validator:
    """Field checks that raise ConfigError naming the file and the dotted field."""

    def __init__(self, path):
        self.path = path

    def fail(self, message, field):
        raise ConfigError(message, path=self.path, field=field)

    @staticmethod
    def _name(prefix, key):
        return key if prefix is None else f"{prefix}.{key}"

    def string(self, d, key, prefix=None):
        val = d.get(key)
        if not isinstance(val, str) or not val:
            self.fail("missing or not a string", self._name(prefix, key))
        return val

    def mapping(self, d, key):
        val = d.get(key)
        if not isinstance(val, dict) or not val:
            self.fail("missing or not a mapping", key)
        return val

    def number(self, d, key, prefix, default, minimum=None):
        val = d.get(key, default)
        if not _is_number(val) or (minimum is not None and val < minimum):
            self.fail(f"must be a number >= {minimum}", self._name(prefix, key))
        return float(val)

    def keys(self, d, allowed, prefix):
        if not isinstance(d, dict):
            self.fail("must be a mapping", prefix)
        bad = set(d) - set(allowed)
        if bad:
            self.fail(f"unknown key; known: {', '.join(sorted(allowed))}", f"{prefix}.{sorted(bad)[0]}")

    def frame_type(self, spec, prefix):
        t = spec.get("type")
        if t is not None and t not in FRAME_TYPES:
            self.fail(f"must be one of {', '.join(FRAME_TYPES)}", prefix + ".type")
        return t

    def actuator(self, a, prefix):
        if not isinstance(a, dict):
            self.fail("must be a mapping with kp, damping, force", prefix)
        self.keys(a, {"kp", "damping", "force"}, prefix)
        return ActuatorSpec(
            kp=self.number(a, "kp", prefix, default=None, minimum=0.0) if "kp" in a else self.fail("missing", prefix + ".kp"),
            damping=self.number(a, "damping", prefix, default=0.0, minimum=0.0),
            force=self.number(a, "force", prefix, default=None, minimum=0.0) if "force" in a else self.fail("missing", prefix + ".force"),
        )


def _per_joint_limits(v, raw: dict, key: str, what: str, prefix: str = "") -> dict[str, float]:
    """``{joint or "default": limit}`` from a ``key: {joint: number}`` mapping."""
    out = {}
    for joint, lim in (raw.get(key) or {}).items():
        if not (_is_number(lim) and lim > 0):
            v.fail(f"must be {what}", f"{prefix}{key}.{joint}")
        out[joint] = float(lim)
    return out


def _lookup(limits: dict, joint: str) -> float | None:
    value = limits.get(joint, limits.get("default"))
    return None if value is None else float(value)
