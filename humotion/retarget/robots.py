"""Robots by name or MJCF path: :func:`load_robot` returns a :class:`Robot` (model + config).

Names: ``humo20`` is the bundled servo humanoid (``humotion/assets/robots/humo20``); ``op3``
and ``g1`` are MuJoCo Menagerie's ROBOTIS OP3 and the Unitree G1 in ``../shared/robots``
(their configs live in ``humotion/assets/robots/<name>/retarget.yaml``). Any other MJCF
works with a config passed explicitly (``humotion robot-config ROBOT.xml`` proposes one).

A config's ``mjcf`` is a path relative to the YAML, absolute, or ``shared:<path>`` for a file
under the shared folder (``../shared`` or ``$HUMOTION_SHARED``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from humotion.errors import ConfigError, RobotConfigMismatch
from humotion.retarget.robot_config import RobotConfig, load_robot_config

ROBOTS_DIR = Path(__file__).resolve().parents[1] / "assets" / "robots"
KNOWN_ROBOTS = ("humo20", "op3", "g1")


@dataclass
class Robot:
    """A robot ready for retargeting.

    Attributes:
        name: robot name (config ``robot``).
        mjcf: path of the MJCF file.
        model: compiled MuJoCo model, joint ranges from the config applied (no floor).
        config: the validated retarget config.
    """

    name: str
    mjcf: Path
    model: mujoco.MjModel
    config: RobotConfig

    @property
    def has_free_joint(self) -> bool:
        return self.model.njnt > 0 and int(self.model.jnt_type[0]) == int(mujoco.mjtJoint.mjJNT_FREE)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Hinge/slide joint names in MJCF order (the columns of qpos after the root)."""
        return tuple(
            self.model.joint(j).name for j in range(self.model.njnt)
            if int(self.model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        )

    def joint_range(self, joint: str) -> tuple[float, float]:
        return tuple(float(x) for x in self.model.joint(joint).range)

    def velocity_limits(self, playback: bool = False) -> dict[str, float]:
        """Joint name -> speed limit in rad/s, for the joints the config limits (``playback``:
        the limits for motions the robot will play, where the config gives them)."""
        return self._limits(lambda j: self.config.velocity_limit(j, playback))

    def acceleration_limits(self) -> dict[str, float]:
        """Joint name -> playback acceleration limit in rad/s^2, for the joints the config limits."""
        return self._limits(self.config.acceleration_limit)

    def _limits(self, of) -> dict[str, float]:
        return {j: of(j) for j in self.joint_names if of(j) is not None}

    @property
    def reference_qpos(self) -> np.ndarray:
        """(nq,) the standing reference pose: qpos0 with the config's ``reference_pose`` angles
        (a model whose zero pose does not stand; keyframe ``humotion_reference`` of :meth:`spec`).
        (model.qpos0 is not changed: MuJoCo measures hinge angles from it.)"""
        q = self.model.qpos0.copy()
        for joint, angle in self.config.reference_pose.items():
            q[self.model.joint(joint).qposadr[0]] = angle
        return q

    def posture(self) -> np.ndarray:
        """(nq,) reference configuration: the config's keyframe (else the standing reference
        pose, :attr:`reference_qpos`), with the config's ``posture`` joint angles on top."""
        key = self.config.posture_keyframe
        q = self.reference_qpos if key is None else self.model.key(key).qpos.copy()
        for joint, angle in self.config.posture.items():
            q[self.model.joint(joint).qposadr[0]] = angle
        return q

    def spec(self) -> mujoco.MjSpec:
        """A fresh MjSpec of the MJCF with the config's joint ranges applied (for building
        derived models: the IK model with a floor, the physics model with servos)."""
        return _spec_with_ranges(self.mjcf, self.config)


def robot_config_path(name: str) -> Path:
    """Bundled config YAML of a known robot name."""
    return ROBOTS_DIR / name / "retarget.yaml"


def load_robot(name_or_mjcf, config=None) -> Robot:
    """Load a robot by name (``humo20``, ``op3``, ``g1``) or MJCF path.

    Args:
        name_or_mjcf: a known robot name, or a path to an MJCF file.
        config: a config YAML path, a RobotConfig, or None (the bundled config of a known
            name, or ``retarget.yaml`` beside the MJCF).
    Raises:
        ConfigError: the config is invalid or cannot be found (names file and field).
        RobotConfigMismatch: the config names a frame, geom or joint the MJCF lacks.
    """
    key = str(name_or_mjcf)
    mjcf_override = None
    if config is None:
        if key in KNOWN_ROBOTS:
            config = robot_config_path(key)
        else:
            mjcf_override = Path(key)
            if not mjcf_override.exists():
                raise ConfigError(
                    f"not a known robot ({', '.join(KNOWN_ROBOTS)}) nor an existing MJCF file", path=key)
            beside = mjcf_override.parent / "retarget.yaml"
            if not beside.exists():
                raise ConfigError(
                    "no robot config for this MJCF: pass --config YAML "
                    f"(`humotion robot-config {key}` proposes one)", path=key)
            config = beside
    elif key not in KNOWN_ROBOTS:
        mjcf_override = Path(key)
    cfg = config if isinstance(config, RobotConfig) else load_robot_config(config)
    mjcf = resolve_mjcf(cfg) if mjcf_override is None else mjcf_override
    if not Path(mjcf).exists():
        raise ConfigError(f"MJCF file not found: {mjcf}", path=cfg.path, field="mjcf")
    spec = _spec_with_ranges(Path(mjcf), cfg)
    try:
        model = spec.compile()
    except Exception as e:  # mujoco raises ValueError with the compiler message
        raise ConfigError(f"MJCF does not compile: {e}", path=mjcf) from None
    robot = Robot(name=cfg.name, mjcf=Path(mjcf).resolve(), model=model, config=cfg)
    check_config_against_model(robot)
    return robot


def load_config_robot(config) -> Robot:
    """The Robot a config describes: its own MJCF (``mjcf:``), ``frame:`` and ``joint_ranges``
    applied; what ``--config`` without ``--robot`` means on every command."""
    from humotion.retarget.robot_config import load_robot_config

    cfg = config if isinstance(config, RobotConfig) else load_robot_config(config)
    return load_robot(resolve_mjcf(cfg), config=cfg)


def resolve_mjcf(cfg: RobotConfig) -> Path:
    """The MJCF a config points at, resolving ``shared:`` paths."""
    text = str(cfg.mjcf)
    marker = "shared:"
    if marker in text:
        from humotion.motion.datasets import shared_root

        rel = text.split(marker, 1)[1].lstrip("/")
        root = shared_root()
        if root is None:
            raise ConfigError(
                f"robot `{cfg.name}` lives in the shared folder ({rel}), which is absent "
                "(expected ../shared or $HUMOTION_SHARED)", path=cfg.path, field="mjcf")
        return root / rel
    return Path(cfg.mjcf)


REFERENCE_KEY = "humotion_reference"


def _spec_with_ranges(mjcf: Path, cfg: RobotConfig) -> mujoco.MjSpec:
    """The MJCF's spec with the config applied: its ``frame`` (the one place a y-up or
    backwards model is turned z-up, +x forward), joint ranges, sites, and the standing
    reference pose as keyframe ``humotion_reference``."""
    try:
        spec = mujoco.MjSpec.from_file(str(mjcf))
    except Exception as e:
        raise ConfigError(f"cannot read MJCF: {e}", path=mjcf) from None
    root_frame = None  # where the turned root's MJCF-frame contents live
    drop_stray_floors(spec)
    pairs_as_contype(spec, mjcf)
    if cfg.frame is not None:
        from humotion.retarget.frames import apply_frame

        if spec.body(cfg.root_body) is None:
            raise RobotConfigMismatch(f"root body `{cfg.root_body}` not found in {mjcf.name}",
                                      path=cfg.path, field="root_body")
        root_frame = apply_frame(spec, cfg.root_body, cfg.frame)
    joints = {j.name: j for j in spec.joints}
    for name, (lo, hi) in cfg.joint_ranges.items():
        if name not in joints:
            raise RobotConfigMismatch(
                f"no joint `{name}` in {mjcf.name}", path=cfg.path, field=f"joint_ranges.{name}")
        # The config is in radians; an MJCF that states its angles in degrees (MuJoCo's default)
        # reads a spec's ranges in degrees too.
        joints[name].range = np.degrees([lo, hi]) if spec.compiler.degree else [lo, hi]
        joints[name].limited = mujoco.mjtLimited.mjLIMITED_TRUE
    bodies = {b.name: b for b in spec.bodies}
    for name, (body, pos, quat) in cfg.sites.items():
        if body not in bodies:
            raise RobotConfigMismatch(f"no body `{body}` in {mjcf.name}", path=cfg.path, field=f"sites.{name}.body")
        site = bodies[body].add_site(name=name, pos=list(pos), quat=list(quat), size=[0.008, 0, 0], group=5)
        if root_frame is not None and body == cfg.root_body:
            site.set_frame(root_frame)  # config sites are in the MJCF's body frame, not the turned one
    if cfg.reference_pose:
        _add_reference_key(spec, mjcf, cfg)
    return spec


def stray_floors(spec: mujoco.MjSpec) -> list:
    """The MJCF's own world planes that are not humotion's floor (z = 0, facing +z): e.g.
    robosuite's GR1 lays its floor 0.97 m below its root, a y-up model's floor stands upright.
    The retargeter puts the soles on z = 0, so such a plane would be a second floor the
    physics stands the robot on, or a wall. Returns their spec geoms."""
    planes = [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
    if not planes:
        return []
    model = spec.compile()
    world = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    stray = []
    for g, geom in zip(world, planes):
        normal = np.zeros(3)
        mujoco.mju_rotVecQuat(normal, np.array([0.0, 0.0, 1.0]), model.geom_quat[g])
        if abs(model.geom_pos[g, 2]) > 1e-6 or normal[2] < 1.0 - 1e-9:
            stray.append(geom)
    return stray


def drop_stray_floors(spec: mujoco.MjSpec) -> list[str]:
    """Delete :func:`stray_floors` from ``spec`` (the sim and the IK then add a floor at z = 0);
    returns a description of each, e.g. ``"plane `floor` at z = -0.970 m"``."""
    out = []
    for geom in stray_floors(spec):
        out.append(f"plane `{geom.name}` at z = {geom.pos[2]:.3f} m" if geom.name else f"a plane at z = {geom.pos[2]:.3f} m")
        spec.delete(geom)
    return out


def pairs_as_contype(spec: mujoco.MjSpec, path: Path | None = None) -> int:
    """Turn an MJCF's explicit ``<pair>`` contacts of geoms that collide with nothing else
    (contype = conaffinity = 0: Menagerie's Apptronik Apollo; the MJX G1 scene, whose feet touch
    the floor through pairs only) into contype/conaffinity bits that let exactly those pairs
    collide, in place: each such geom gets a bit of its own as contype, its partners get that bit
    in their conaffinity (and it theirs, where they too are such geoms), and it takes the pair's
    condim, friction and solref. Every stage reads collisions from those bits (the proposal's
    feet and pairs, the IK's limits, the metric, the check). Returns how many pairs were turned;
    ConfigError where the free bits do not suffice."""
    geoms = {g.name: g for g in spec.geoms if g.name}

    def pair_only(n: str) -> bool:
        return not (geoms[n].contype or geoms[n].conaffinity)

    pairs = [p for p in spec.pairs if p.geomname1 in geoms and p.geomname2 in geoms
             and (pair_only(p.geomname1) or pair_only(p.geomname2))]
    if not pairs:
        return 0
    names = sorted({n for p in pairs for n in (p.geomname1, p.geomname2) if pair_only(n)})
    used = 0
    for g in spec.geoms:
        used |= int(g.contype) | int(g.conaffinity)
    free = [b for b in range(32) if not used >> b & 1]
    if len(free) < len(names):
        raise ConfigError(f"{len(names)} geoms collide only through explicit <pair>s, more than the "
                          f"{len(free)} free contype bits", path=path, field="pair")
    bit = {n: 1 << b for n, b in zip(names, free)}
    for n in names:
        geoms[n].contype = bit[n]
    for p in pairs:
        ends = (p.geomname1, p.geomname2)
        for n, other in (ends, ends[::-1]):
            if n in bit:
                geoms[other].conaffinity |= bit[n]
                g = geoms[n]
                g.condim = max(int(g.condim), int(p.condim))
                g.friction = np.maximum(g.friction, p.friction[:3])
                g.solref = p.solref
        spec.delete(p)
    return len(pairs)


def _add_reference_key(spec: mujoco.MjSpec, mjcf: Path, cfg: RobotConfig) -> None:
    model = spec.compile()
    q = model.qpos0.copy()
    for joint, angle in cfg.reference_pose.items():
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        if j < 0:
            raise RobotConfigMismatch(f"no joint `{joint}` in {mjcf.name}", path=cfg.path,
                                      field=f"reference_pose.{joint}")
        lo, hi = model.jnt_range[j]
        if model.jnt_limited[j] and not lo - 1e-6 <= angle <= hi + 1e-6:
            raise RobotConfigMismatch(f"angle {angle} outside the joint range [{lo}, {hi}]", path=cfg.path,
                                      field=f"reference_pose.{joint}")
        q[model.jnt_qposadr[j]] = angle
    spec.add_key(name=REFERENCE_KEY, qpos=q.tolist())


def frame_type_of(model: mujoco.MjModel, name: str, frame_type: str | None) -> str | None:
    """Resolve a frame name to "site", "body" or "geom" (that order when not given); None if absent."""
    kinds = (frame_type,) if frame_type else ("site", "body", "geom")
    for kind in kinds:
        obj = {"site": mujoco.mjtObj.mjOBJ_SITE, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}[kind]
        if mujoco.mj_name2id(model, obj, name) >= 0:
            return kind
    return None


def body_of(model: mujoco.MjModel, name: str, frame_type: str | None) -> int:
    """The id of the body a configured frame (a body, site or geom of that name) moves with."""
    kind = frame_type_of(model, name, frame_type)
    if kind == "site":
        return int(model.site_bodyid[model.site(name).id])
    if kind == "geom":
        return int(model.geom_bodyid[model.geom(name).id])
    return int(model.body(name).id)


def collision_geoms(model: mujoco.MjModel, name: str) -> list[int] | None:
    """Geom ids for a config name: the geom of that name, else every colliding geom of the body
    of that name; None when neither exists."""
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if gid >= 0:
        return [gid]
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid < 0:
        return None
    return [g for g in range(model.ngeom)
            if model.geom_bodyid[g] == bid and (model.geom_contype[g] or model.geom_conaffinity[g])]


def check_config_against_model(robot: Robot) -> None:
    """Every name the config uses must exist in the MJCF; raise RobotConfigMismatch otherwise."""
    m, cfg, src = robot.model, robot.config, robot.mjcf.name

    def fail(what, field):
        raise RobotConfigMismatch(f"{what} not found in {src}", path=cfg.path, field=field)

    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, cfg.root_body) < 0:
        fail(f"root body `{cfg.root_body}`", "root_body")
    if not robot.has_free_joint:
        raise RobotConfigMismatch(f"{src} has no free joint on its root body (a floating base is needed)",
                                  path=cfg.path, field="root_body")
    for t in cfg.targets:
        if frame_type_of(m, t.frame, t.frame_type) is None:
            fail(f"{t.frame_type or 'site/body/geom'} `{t.frame}`", f"targets.{t.joint}.frame")
    for f in cfg.feet:
        if frame_type_of(m, f.frame, f.frame_type) is None:
            fail(f"{f.frame_type or 'site/body/geom'} `{f.frame}`", f"feet.{f.side}.frame")
        for g in f.geoms:
            if collision_geoms(m, g) is None:
                fail(f"geom or body `{g}`", f"feet.{f.side}.geoms")
    for i, pair in enumerate(cfg.collision_pairs):
        for group in pair:
            for g in group:
                if collision_geoms(m, g) is None:
                    fail(f"geom or body `{g}`", f"collision_pairs[{i}]")
    joints = set(robot.joint_names)
    for key, limits in (("velocity_limits", cfg.velocity_limits),
                        ("playback.velocity_limits", cfg.playback_velocity_limits),
                        ("playback.acceleration_limits", cfg.playback_acceleration_limits)):
        for j in limits:
            if j != "default" and j not in joints:
                fail(f"joint `{j}`", f"{key}.{j}")
    for j in cfg.actuators:
        if j not in joints:
            fail(f"joint `{j}`", f"actuators.joints.{j}")
    for j, angle in cfg.posture.items():
        if j not in joints:
            fail(f"joint `{j}`", f"posture.{j}")
        lo, hi = robot.joint_range(j)
        if robot.model.joint(j).limited[0] and not lo <= angle <= hi:
            raise RobotConfigMismatch(f"posture angle {angle} outside the joint range [{lo}, {hi}]",
                                      path=cfg.path, field=f"posture.{j}")
    if cfg.posture_keyframe is not None and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, cfg.posture_keyframe) < 0:
        fail(f"keyframe `{cfg.posture_keyframe}`", "posture_keyframe")


__all__ = ["Robot", "load_robot", "KNOWN_ROBOTS", "robot_config_path"]
