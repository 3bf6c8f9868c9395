"""`SimRobot`: the robot as the physics check sees it.

A MuJoCo model with a floor and position servos, plus the facts the check needs: which
geoms are feet, which body is the root (torso or pelvis), each joint's servo speed and
torque limit. Built from a robot loaded by :func:`humotion.retarget.robots.load_robot`, a
robot name, an MJCF path, or a ready ``mujoco.MjModel``.

Where no robot config says which geoms are feet, the collision geoms of bodies named like
``*foot*``, ``*ank*_roll*`` or ``*ankle_roll*`` are taken, left/right by an ``l_``/``left``
or ``r_``/``right`` prefix.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from humotion.errors import ConfigError, InputError
from humotion.retarget.robots import drop_stray_floors, pairs_as_contype
from humotion.sim.actuators import (
    Servo,
    default_servos,
    hinge_joints,
    install_servos,
    unservoed_joints,
)
from humotion.sim.settings import Settings, default_settings

BUNDLED_ROBOTS = Path(__file__).resolve().parents[1] / "assets" / "robots"
SIDES = ("left", "right")
_DRIVEN = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
_FOOT_BODY = re.compile(r"foot|ank\w*_roll|ankle_roll|sole", re.IGNORECASE)


@dataclass
class SimRobot:
    """A robot ready for the physics check.

    Attributes:
        name: robot name.
        model: compiled MjModel with a floor plane and one position actuator per driven joint.
        joint_names: (J,) names of the hinge joints, in qpos order.
        qpos_adr: (J,) qpos address of each joint.
        dof_adr: (J,) dof address of each joint.
        has_free_joint: True when the root is floating (qpos[0:7] = pos, wxyz quat).
        root_body: body id of the root (pelvis or torso), used for tilt and height.
        foot_geoms: side -> (n,) geom ids of that foot's collision geoms.
        floor_geom: geom id of the floor plane.
        joint_actuator: (J,) actuator id driving each joint, -1 where none.
        force_limits: (J,) N m torque limit of each joint's actuator (inf where unlimited).
        force_limit_sources: (J,) where each limit came from ("config actuators.joints.<j>",
            "MJCF motor range (ctrlrange x gear)", ...; "not compared: ..." where inf).
        velocity_limits: (J,) rad/s servo speed limit of each joint.
        mjcf: the MJCF file, when the model came from one.
    """

    name: str
    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    has_free_joint: bool
    root_body: int
    foot_geoms: dict[str, np.ndarray]
    floor_geom: int
    joint_actuator: np.ndarray
    force_limits: np.ndarray
    velocity_limits: np.ndarray
    force_limit_sources: tuple[str, ...] = ()
    mjcf: Path | None = None
    posture_key: int = -1

    @property
    def torque_limits(self) -> dict[str, dict]:
        """joint -> ``{"limit_nm": float | None, "source": str}``: what the torque check compares
        each joint's torque against; ``limit_nm`` None (with the reason in ``source``) where the
        joint has no force limit and so is not compared."""
        sources = self.force_limit_sources or ("",) * len(self.joint_names)
        return {j: {"limit_nm": float(f) if np.isfinite(f) else None, "source": s}
                for j, f, s in zip(self.joint_names, self.force_limits, sources)}

    @property
    def posture(self) -> np.ndarray:
        """(nq,) reference standing configuration: the config's keyframe, a keyframe named
        "stand"/"home", else qpos0."""
        if self.posture_key >= 0:
            return self.model.key_qpos[self.posture_key].copy()
        return self.model.qpos0.copy()

    # -- derived -------------------------------------------------------------------------
    @property
    def all_foot_geoms(self) -> np.ndarray:
        return np.concatenate([self.foot_geoms[s] for s in SIDES])

    @property
    def foot_touch_geoms(self) -> set[int]:
        """Geom ids that may touch the floor without it being a fall: the feet's geoms and every
        colliding geom on a body below a foot body (toes behind a toe joint, which the sole
        geoms, all on one body, leave out)."""
        m = self.model
        feet = set(self.foot_bodies.values())

        def below_foot(b: int) -> bool:
            while b > 0:
                if b in feet:
                    return True
                b = int(m.body_parentid[b])
            return False

        out = set(self.all_foot_geoms.tolist())
        out.update(g for g in range(m.ngeom) if _is_collision(m, g) and below_foot(int(m.geom_bodyid[g])))
        return out

    @property
    def foot_bodies(self) -> dict[str, int]:
        """side -> body id that carries that foot's geoms."""
        return {s: int(self.model.geom_bodyid[g[0]]) for s, g in self.foot_geoms.items()}

    @property
    def total_mass(self) -> float:
        return float(self.model.body_subtreemass[0])

    def body_name(self, body: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"

    def geom_name(self, geom: int) -> str:
        name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, geom)
        return name or f"{self.body_name(int(self.model.geom_bodyid[geom]))}/geom{geom}"

    def model_qpos(self, robot_motion) -> np.ndarray:
        """(T, nq) model qpos from a RobotMotion, mapping its joints by name.

        Joints of the model that the motion does not name keep their ``qpos0`` value.
        """
        if robot_motion.has_free_joint != self.has_free_joint:
            raise InputError(
                f"motion {'has' if robot_motion.has_free_joint else 'lacks'} a free joint, "
                f"robot {self.name} {'has' if self.has_free_joint else 'lacks'} one",
                field="has_free_joint",
            )
        index = {n: i for i, n in enumerate(self.joint_names)}
        T = robot_motion.num_frames
        q = np.tile(self.model.qpos0, (T, 1))
        if self.has_free_joint:
            q[:, :7] = robot_motion.qpos[:, :7]
        angles = robot_motion.joint_angles
        for c, name in enumerate(robot_motion.joint_names):
            if name not in index:
                raise InputError(f"robot {self.name} has no joint of this name", field=name)
            q[:, self.qpos_adr[index[name]]] = angles[:, c]
        return q

    def robot_motion(self, qpos: np.ndarray, fps: float, **kwargs):
        """A RobotMotion of model qpos (T, nq) on this robot, joints in model order."""
        from humotion.motion.robot_motion import RobotMotion

        cols = list(range(7)) if self.has_free_joint else []
        cols += list(self.qpos_adr)
        return RobotMotion(
            qpos=np.asarray(qpos)[:, cols], fps=fps, joint_names=self.joint_names, robot=self.name,
            has_free_joint=self.has_free_joint, **kwargs,
        )


# -- building ------------------------------------------------------------------------------

def _robot_facts(robot) -> dict:
    """What a :class:`humotion.retarget.robots.Robot` tells the check (root, feet, limits, servos)."""
    cfg = getattr(robot, "config", None)
    facts = {"name": getattr(robot, "name", None), "mjcf": getattr(robot, "mjcf", None)}
    if cfg is None:
        return facts
    facts["root_body"] = getattr(cfg, "root_body", None)
    feet = getattr(cfg, "feet", None) or ()
    if feet:
        facts["foot_geoms"] = {f.side: list(f.geoms) for f in feet}
    facts["velocity_limits"] = dict(getattr(cfg, "velocity_limits", {}) or {}) or None
    facts["posture_keyframe"] = getattr(cfg, "posture_keyframe", None)
    if facts["posture_keyframe"] is None and getattr(cfg, "reference_pose", None):
        from humotion.retarget.robots import REFERENCE_KEY

        facts["posture_keyframe"] = REFERENCE_KEY  # the standing pose of a model whose zero pose is not
    facts["actuators_default"] = getattr(cfg, "actuators_default", None)
    facts["actuators"] = dict(getattr(cfg, "actuators", {}) or {})
    spec = getattr(robot, "spec", None)
    if callable(spec):
        facts["spec"] = spec
    return facts


def resolve_mjcf(name_or_path) -> Path:
    """An MJCF path from a bundled robot name (``humo20``) or a file path."""
    p = Path(str(name_or_path))
    if p.suffix.lower() == ".xml":
        if not p.is_file():
            raise InputError("no such MJCF file", path=p)
        return p
    bundled = BUNDLED_ROBOTS / str(name_or_path) / f"{name_or_path}.xml"
    if bundled.is_file():
        return bundled
    known = sorted(d.name for d in BUNDLED_ROBOTS.iterdir() if d.is_dir()) if BUNDLED_ROBOTS.is_dir() else []
    raise InputError(f"unknown robot; bundled robots: {', '.join(known) or 'none'}, or give an MJCF path",
                     field=str(name_or_path))


def _load_robot_object(name_or_path):
    """The retarget stage's Robot for a name or MJCF path, or None while that loader is absent."""
    try:
        from humotion.retarget.robots import load_robot
    except ImportError:
        return None
    try:
        return load_robot(str(name_or_path))
    except (ConfigError, InputError, FileNotFoundError):
        return None


def _has_floor(spec: mujoco.MjSpec) -> bool:
    return any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.worldbody.geoms)


def _add_floor(spec: mujoco.MjSpec) -> None:
    tex = spec.add_texture(name="humotion_floor_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.82, 0.84, 0.86], rgb2=[0.66, 0.69, 0.72])
    mat = spec.add_material(name="humotion_floor_mat", texrepeat=[8, 8], texuniform=True)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            material=mat.name)


def _is_collision(model: mujoco.MjModel, g: int) -> bool:
    return bool(model.geom_contype[g] or model.geom_conaffinity[g])


def _side_of(name: str) -> str | None:
    n = name.lower()
    if n.startswith(("l_", "left")) or "_l_" in n or n.endswith("_l"):
        return "left"
    if n.startswith(("r_", "right")) or "_r_" in n or n.endswith("_r"):
        return "right"
    return None


def _detect_feet(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """side -> collision geoms of the foot bodies, found by body name."""
    feet: dict[str, list[int]] = {"left": [], "right": []}
    for b in range(1, model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
        side = _side_of(name)
        if side is None or not _FOOT_BODY.search(name):
            continue
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b and _is_collision(model, g)]
        if geoms and not feet[side]:
            feet[side] = geoms
    for side in SIDES:
        if not feet[side]:
            raise ConfigError(
                f"cannot tell which geoms are the {side} foot; give foot_geoms in the robot config",
                field=f"foot_geoms.{side}",
            )
    return {s: np.array(g, int) for s, g in feet.items()}


def _geom_ids(model, names, side) -> np.ndarray:
    ids = []
    for n in ([names] if isinstance(names, str) else names):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, str(n))
        if g < 0:
            b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, str(n))
            if b < 0:
                raise ConfigError("no geom or body of this name in the MJCF", field=f"foot_geoms.{side}: {n}")
            ids += [i for i in range(model.ngeom) if model.geom_bodyid[i] == b and _is_collision(model, i)]
        else:
            ids.append(g)
    return np.array(ids, int)


def _custom_numeric(model: mujoco.MjModel, name: str) -> float | None:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        return None
    return float(model.numeric_data[model.numeric_adr[i]])


def build_sim_robot(robot, settings: Settings | None = None) -> SimRobot:
    """A :class:`SimRobot` from a Robot object, a robot name, an MJCF path or an MjModel.

    A floor plane is added where the MJCF has none; every joint without a position servo (none,
    or a torque motor) gets one (:mod:`humotion.sim.actuators`; its motor removed).
    """
    if isinstance(robot, SimRobot):
        return robot
    cached = _CACHE.get(id(robot))
    if cached is not None and cached[0] is robot and cached[2] is settings:
        return cached[1]
    sim = _build(robot, settings)
    if not isinstance(robot, (str, Path)):  # objects are reused across calls (e.g. one per candidate)
        _CACHE.clear()
        _CACHE[id(robot)] = (robot, sim, settings)
    return sim


_CACHE: dict[int, tuple] = {}


def _build(robot, settings: Settings | None) -> SimRobot:
    settings = settings or default_settings()
    if isinstance(robot, mujoco.MjModel):
        return _finish(robot, {}, None, "mjmodel", settings)
    if isinstance(robot, (str, Path)):
        obj = _load_robot_object(robot)
        facts = _robot_facts(obj) if obj is not None else {}
        if not facts.get("mjcf"):
            facts["mjcf"] = resolve_mjcf(robot)
    else:
        facts = _robot_facts(robot)
        if not facts.get("mjcf"):
            model = getattr(robot, "model", None)
            if isinstance(model, mujoco.MjModel):
                return _finish(model, facts, None, facts.get("name") or "robot", settings)
            raise InputError("robot object names no MJCF file and holds no MjModel", field="robot")
    mjcf = Path(facts["mjcf"])
    try:
        spec = facts["spec"]() if "spec" in facts else mujoco.MjSpec.from_file(str(mjcf))
    except (ConfigError, InputError):
        raise
    except Exception as e:  # mujoco raises ValueError with the parser message
        raise InputError(f"cannot read MJCF ({e})", path=mjcf) from None
    drop_stray_floors(spec)  # a plane off z = 0 (or not facing up) would be a second floor
    pairs_as_contype(spec, mjcf)  # (a spec from the Robot has none left)
    if not _has_floor(spec):
        _add_floor(spec)
    servos = _servos(spec, facts, settings)
    if servos:
        install_servos(spec, servos)
        # Servos have rotor inertia; without it stiff gains on light links are unstable.
        for j in spec.joints:
            if j.name in servos and j.armature == 0:
                j.armature = settings.armature
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    facts["servo_sources"] = {j: s.source for j, s in servos.items()}
    try:
        model = spec.compile()
    except Exception as e:
        raise InputError(f"MJCF does not compile ({e})", path=mjcf) from None
    name = facts.get("name") or mjcf.stem
    return _finish(model, facts, mjcf, name, settings)


def _servos(spec: mujoco.MjSpec, facts: dict, settings: Settings) -> dict[str, Servo]:
    """The position servos to add: one per joint the MJCF does not drive by position, from the
    config's ``actuators:`` (the joint's entry, else its default), else :func:`default_servos`;
    and one per joint the config's ``actuators.joints`` names that has an MJCF servo, in its place
    (an RL model's soft gains, kp below the gravity's pull on the joint, cannot hold a stand)."""
    unservoed = set(unservoed_joints(spec))
    per_joint, default = facts.get("actuators") or {}, facts.get("actuators_default")
    joints = [j for j in hinge_joints(spec) if j in unservoed or j in per_joint]
    derived = default_servos(spec, settings.kp_per_kg, settings.force_per_kg, settings.kv_ratio,
                             [j for j in joints if j not in per_joint and default is None])
    out = {}
    for j in joints:
        given, where = (per_joint[j], f"config actuators.joints.{j}") if j in per_joint else (default, "config actuators.default")
        if j not in unservoed:
            where += ", in place of the MJCF's servo"
        out[j] = derived[j] if given is None else Servo(kp=given.kp, kv=given.damping, force=given.force, source=where)
    return out


def _force_limits(model: mujoco.MjModel, hinges: list[int], joint_actuator: np.ndarray,
                  installed: Mapping[str, str]) -> tuple[np.ndarray, tuple[str, ...]]:
    """(J,) N m torque limit of each joint (inf where none) and (J,) where it came from."""
    limits = np.full(len(hinges), np.inf)
    sources = []
    for k, j in enumerate(hinges):
        a = int(joint_actuator[k])
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or ""
        source = "not compared: no actuator drives it" if a < 0 else "not compared: its actuator has no force limit"
        if a >= 0 and model.actuator_forcelimited[a]:
            gear = abs(model.actuator_gear[a, 0]) or 1.0
            limits[k] = np.max(np.abs(model.actuator_forcerange[a])) * gear
            source = installed.get(name, "MJCF actuator forcerange")
        if model.jnt_actfrclimited[j] and np.max(np.abs(model.jnt_actfrcrange[j])) < limits[k]:
            limits[k] = np.max(np.abs(model.jnt_actfrcrange[j]))
            source = "MJCF joint actuatorfrcrange"
        sources.append(source)
    return limits, tuple(sources)


def _finish(model: mujoco.MjModel, facts: dict, mjcf, name: str, settings: Settings) -> SimRobot:
    floors = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
              and model.geom_bodyid[g] == 0]
    if not floors:
        raise InputError("the model has no floor plane; pass an MJCF file so one can be added", field="floor")
    hinges = [j for j in range(model.njnt) if int(model.jnt_type[j]) in _DRIVEN]
    names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in hinges)
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if free and model.jnt_qposadr[free[0]] != 0:
        raise InputError("the free joint must come first in qpos", field="freejoint")
    root_name = facts.get("root_body")
    if root_name:
        root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, str(root_name))
        if root < 0:
            raise ConfigError("no body of this name in the MJCF", field=f"root_body: {root_name}")
    else:
        root = int(model.jnt_bodyid[free[0]]) if free else 1
    if facts.get("foot_geoms"):
        feet = {s: _geom_ids(model, facts["foot_geoms"][s], s) for s in SIDES}
    else:
        feet = _detect_feet(model)
    joint_actuator = np.full(len(hinges), -1, int)
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        j = int(model.actuator_trnid[a, 0])
        if j in hinges:
            joint_actuator[hinges.index(j)] = a
    force_limits, sources = _force_limits(model, hinges, joint_actuator, facts.get("servo_sources") or {})
    vel = _velocity_limits(model, names, facts.get("velocity_limits"), settings)
    key = -1
    for kname in (facts.get("posture_keyframe"), "stand", "home"):
        if kname and (key := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, kname)) >= 0:
            break
    return SimRobot(
        name=str(name), model=model, joint_names=names,
        qpos_adr=np.array([model.jnt_qposadr[j] for j in hinges], int),
        dof_adr=np.array([model.jnt_dofadr[j] for j in hinges], int),
        has_free_joint=bool(free), root_body=int(root), foot_geoms=feet, floor_geom=int(floors[0]),
        joint_actuator=joint_actuator, force_limits=force_limits, force_limit_sources=sources,
        velocity_limits=vel, mjcf=None if mjcf is None else Path(mjcf), posture_key=int(key),
    )


def _velocity_limits(model, names, given, settings: Settings) -> np.ndarray:
    """Servo speed limits (J,) rad/s: the MJCF's ``servo_max_velocity`` (the servo's own), else
    the retarget config's velocity limits (``given``; planning limits, at or below the servo's),
    else the settings' default."""
    servo = _custom_numeric(model, "servo_max_velocity")
    if servo:
        return np.full(len(names), float(servo))
    fallback = settings.default_velocity_limit
    if given is None:
        return np.full(len(names), fallback)
    if isinstance(given, Mapping):
        default = given.get("default", fallback)
        return np.array([float(given.get(n, default)) for n in names])
    return np.full(len(names), float(given))
