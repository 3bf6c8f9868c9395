"""Position servos for the joints an MJCF does not drive by position (none, or motors).

The physics check plays a plan on position servos. A joint with a position actuator keeps it;
a joint with none, or driven by a torque motor (dm_control / gymnasium humanoids), gets one
``<position>`` actuator through :class:`mujoco.MjSpec`, its motor removed. Gains and force
limits come from the robot config's ``actuators:`` section, else from defaults
(:func:`default_servos`): kp and kv scaled with the robot's mass (as for the Unitree G1), the
force limit from the motor's own torque range (ctrlrange x gear, or its forcerange) where
there is a motor, else scaled with the mass. Every servo says where its force limit came from
(:attr:`Servo.source`), so the torque check can say per joint what it compared against.

:func:`stance_servos` derives the gains from what each joint carries when the robot stands
(:func:`gravity_loads`): kp a multiple of the gravity's toppling stiffness m g r of the load (a
leg joint carries its share of the whole body over the sole, any other joint its subtree), kv
near-critical for the load's inertia m r^2 about the joint. A mass-proportional kp is too soft
for the legs of a heavy robot and needlessly stiff for its fingers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from humotion.errors import ConfigError

_DRIVEN = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
UNREAL_FORCE = 1000.0  # N m: a motor range this large is a placeholder (robosuite's GR1T2: +-20000), not a motor
_TRUE = mujoco.mjtLimited.mjLIMITED_TRUE
_AUTO = mujoco.mjtLimited.mjLIMITED_AUTO


@dataclass(frozen=True)
class Servo:
    """A position servo to add: gain kp (N m/rad), damping gain kv (N m s/rad), symmetric force
    limit (N m), and ``source``: where the force limit came from (said in the torque check)."""

    kp: float
    kv: float
    force: float
    source: str


def _per_joint(value, joints: list[str], what: str) -> dict[str, float]:
    """Expand a scalar or a {joint: value} mapping (with optional "default") to every joint."""
    if isinstance(value, Mapping):
        default = value.get("default")
        out = {}
        for j in joints:
            v = value.get(j, default)
            if v is None:
                raise ConfigError(f"no {what} for this joint (and no 'default')", field=j)
            out[j] = float(v)
        return out
    return {j: float(value) for j in joints}


def hinge_joints(spec: mujoco.MjSpec) -> list[str]:
    """Names of the hinge and slide joints of ``spec`` (the ones a servo can drive)."""
    return [j.name for j in spec.joints if j.type in _DRIVEN and j.name]


def _is_limited(flag, lo_hi) -> bool:
    return flag == _TRUE or (flag == _AUTO and lo_hi[1] > lo_hi[0])


def is_position_servo(act) -> bool:
    """True for an actuator with position feedback (``<position>``: affine bias, -kp on qpos)."""
    return act.biastype == mujoco.mjtBias.mjBIAS_AFFINE and act.biasprm[1] < 0


def joint_actuators(spec: mujoco.MjSpec) -> dict[str, list]:
    """joint name -> the actuators of ``spec`` that act on it directly (joint transmission)."""
    out: dict[str, list] = {}
    for act in spec.actuators:
        if act.trntype in (mujoco.mjtTrn.mjTRN_JOINT, mujoco.mjtTrn.mjTRN_JOINTINPARENT) and act.target:
            out.setdefault(act.target, []).append(act)
    return out


def unservoed_joints(spec: mujoco.MjSpec) -> list[str]:
    """Hinge/slide joints with no position servo (none at all, or only motors), in MJCF order."""
    acts = joint_actuators(spec)
    return [j for j in hinge_joints(spec) if not any(is_position_servo(a) for a in acts.get(j, []))]


def motor_torque(act) -> float | None:
    """The largest torque (N m) a motor on a joint can give: its forcerange where force-limited,
    else max |ctrlrange| x |gear| where ctrl-limited; None where unbounded."""
    gear = abs(float(act.gear[0])) or 1.0
    limits = []
    if _is_limited(act.forcelimited, act.forcerange):
        limits.append(float(np.max(np.abs(act.forcerange))))
    if _is_limited(act.ctrllimited, act.ctrlrange):
        limits.append(float(np.max(np.abs(act.ctrlrange))) * gear)
    return min(limits) if limits else None


def default_servos(spec: mujoco.MjSpec, kp_per_kg: float, force_per_kg: float, kv_ratio: float,
                   joints: list[str] | None = None) -> dict[str, Servo]:
    """Default servos for ``joints`` (default: :func:`unservoed_joints`), from the robot's mass
    and its motors.

    kp = kp_per_kg x mass, kv = kv_ratio x kp; force = the joint's motor torque
    (:func:`motor_torque`) where it has a bounded motor, else force_per_kg x mass.
    """
    joints = unservoed_joints(spec) if joints is None else list(joints)
    mass = float(spec.compile().body_subtreemass[0])
    acts = joint_actuators(spec)
    kp = kp_per_kg * mass
    out = {}
    for j in joints:
        torques = [t for t in (motor_torque(a) for a in acts.get(j, [])) if t is not None]
        if torques:
            force, source = sum(torques), "MJCF motor range (ctrlrange x gear)"
        else:
            force, source = force_per_kg * mass, f"default: {force_per_kg:g} N m/kg x {mass:.3g} kg"
        out[j] = Servo(kp=kp, kv=kv_ratio * kp, force=force, source=source)
    return out


def install_servos(spec: mujoco.MjSpec, servos: Mapping[str, Servo]) -> list[str]:
    """Replace the joint actuators (motors) of each joint in ``servos`` by its position servo
    (in place); the names of the servos added (``<joint>_act``), in ``servos`` order."""
    acts = joint_actuators(spec)
    for j in servos:
        for act in acts.get(j, []):
            spec.delete(act)
    return add_position_actuators(spec, {j: s.kp for j, s in servos.items()},
                                  {j: s.force for j, s in servos.items()},
                                  {j: s.kv for j, s in servos.items()}, joints=list(servos))


def add_position_actuators(
    spec: mujoco.MjSpec,
    kp,
    force_limit,
    kv=0.0,
    joints: list[str] | None = None,
) -> list[str]:
    """Add one position actuator per joint to ``spec`` (in place).

    Args:
        spec: the robot's MjSpec (not compiled yet).
        kp: position gain, N m/rad: a number or {joint: gain, "default": gain}.
        force_limit: symmetric torque limit, N m: a number or a mapping as for ``kp``.
        kv: damping gain, N m s/rad: a number or a mapping.
        joints: joints to drive; all hinge/slide joints when None.
    Returns:
        The names of the actuators added (``<joint>_act``), in joint order.
    """
    joints = hinge_joints(spec) if joints is None else list(joints)
    known = set(hinge_joints(spec))
    for j in joints:
        if j not in known:
            raise ConfigError("no such hinge joint in the MJCF", field=j)
    kp_j = _per_joint(kp, joints, "kp")
    force_j = _per_joint(force_limit, joints, "force limit")
    kv_j = _per_joint(kv, joints, "kv")
    limited = {jt.name: _is_limited(jt.limited, jt.range) for jt in spec.joints}
    names = []
    for j in joints:
        if not (kp_j[j] > 0 and np.isfinite(kp_j[j])):
            raise ConfigError(f"kp must be positive, got {kp_j[j]}", field=j)
        if not force_j[j] > 0:
            raise ConfigError(f"force limit must be positive, got {force_j[j]}", field=j)
        act = spec.add_actuator(name=f"{j}_act", target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        # A servo of its own: nothing from the MJCF's default class (a motor's gear or ctrlrange).
        act.gear = np.array([1.0, 0, 0, 0, 0, 0])
        act.ctrllimited, act.ctrlrange = mujoco.mjtLimited.mjLIMITED_FALSE, np.zeros(2)
        act.set_to_position(kp=kp_j[j], kv=max(kv_j[j], 0.0), inheritrange=limited.get(j, False))
        act.forcelimited = _TRUE
        act.forcerange = np.array([-force_j[j], force_j[j]])
        names.append(act.name)
    return names


STIFFNESS_RATIO = 10.0  # kp / (m g r): a pose sags at most ~1/10 rad under its full gravity lever
DAMPING_RATIO = 1.0     # kv = 2 zeta sqrt(kp I): critical damping of the load's inertia


@dataclass(frozen=True)
class Load:
    """What a joint carries in a standing pose: the static gravity torque about its axis plus
    its own spring's pull (MJCF ``stiffness`` times the angle from the spring's rest) ``torque``
    (N m), the toppling stiffness m g r of its load plus the spring's ``stiffness`` (N m/rad)
    and the load's inertia m r^2 about the joint ``inertia`` (kg m^2)."""

    torque: float
    stiffness: float
    inertia: float


def gravity_loads(model: mujoco.MjModel, data: mujoco.MjData, up, stance: Mapping[int, np.ndarray]) -> dict[str, Load]:
    """Per hinge joint, its :class:`Load` with the robot in the pose of ``data`` (kinematics done).

    Args:
        up: (3,) up in the model frame (gravity is -9.81 m/s^2 along it, whatever the model's).
        stance: sole body id -> (3,) sole centre of each foot the robot stands on; each carries
            an equal share of the weight. A joint on the path from the root to a sole body carries
            that share of the body above it (the floor pushes up at the sole); any other joint
            its own subtree, a joint beyond a sole body (a toe) that share on its own lever.
    """
    up = np.asarray(up, float)
    g = 9.81
    parents = model.body_parentid
    root = int(model.body_rootid[next(iter(stance))])
    total = float(model.body_subtreemass[root])
    mujoco.mj_comPos(model, data)
    com = data.subtree_com[root]
    share = total / len(stance)  # of the weight, on each sole

    def below(b: int, top: int) -> bool:
        while b > 0 and b != top:
            b = int(parents[b])
        return b == top

    out = {}
    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in (int(t) for t in _DRIVEN):
            continue
        b = int(model.jnt_bodyid[j])
        p, axis = data.xanchor[j], data.xaxis[j]
        sub = [c for c in range(model.nbody) if below(c, b)]
        weight = sum(np.cross(data.xipos[c] - p, -g * model.body_mass[c] * up) for c in sub)
        feet = [a for a in stance if below(a, b)]
        if feet:
            torque = axis @ (np.cross(stance[feet[0]] - p, g * share * up) + weight)
            # It holds its share of the body above it up against gravity, an inverted pendulum.
            below_mass = float(model.body_subtreemass[b])
            mass = (total - below_mass) / len(stance)
            above = (total * com - below_mass * data.subtree_com[b]) / max(total - below_mass, 1e-9)
            r = float(np.linalg.norm(above - p))
        else:
            mass = float(model.body_subtreemass[b])
            torque, r = axis @ weight, float(np.linalg.norm(data.subtree_com[b] - p))
        inertia = mass * r * r
        if not feet and any(below(b, a) for a in stance):
            # Beyond the sole (a toe): what it carries standing is its own weight, but once the
            # body leans onto it the floor pushes it with the foot's share. dm_control's CMU
            # humanoid held its toes with 1e-3 of the stiffest joint's kp, and they folded 0.8 rad
            # under a bow. Its inertia stays its own (the damping is for its own motion).
            mass = max(mass, share)
        # A joint spring (MJCF stiffness) pulls toward its rest angle: the servo holds that too.
        k = float(model.jnt_stiffness[j])
        spring = k * (float(data.qpos[model.jnt_qposadr[j]]) - float(model.qpos_spring[model.jnt_qposadr[j]]))
        out[model.joint(j).name] = Load(torque=float(torque) + spring, stiffness=mass * g * r + k,
                                        inertia=inertia + float(model.dof_armature[model.jnt_dofadr[j]]))
    return out


def stance_servos(servos: Mapping[str, Servo], loads: Mapping[str, Load], stiffness_ratio: float = STIFFNESS_RATIO,
                  damping_ratio: float = DAMPING_RATIO, armature: float = 0.0) -> dict[str, Servo]:
    """``servos`` (their force limits) with kp and kv from the joints' ``loads``.

    kp = stiffness_ratio x the load's toppling stiffness (at least 1e-3 of the stiffest joint's,
    for a joint that carries nothing), kv = 2 damping_ratio sqrt(kp (I + armature)), where
    ``armature`` is the rotor inertia the sim gives joints that have none.
    """
    floor = 1e-3 * max((ld.stiffness for ld in loads.values()), default=1.0)
    out = {}
    for j, sv in servos.items():
        ld = loads[j]
        kp = stiffness_ratio * max(ld.stiffness, floor)
        out[j] = replace(sv, kp=kp, kv=2.0 * damping_ratio * float(np.sqrt(kp * (ld.inertia + armature))))
    return out


def joint_force_limits(spec: mujoco.MjSpec) -> dict[str, float]:
    """joint -> the torque limit (N m) of its actuators in the MJCF: a position servo's
    forcerange, a motor's :func:`motor_torque`, at most the joint's own ``actuatorfrcrange``
    (Menagerie's Booster T1 bounds its servos there only); joints without a bound are left out."""
    joints = {jt.name: jt for jt in spec.joints}
    out = {}
    for j, acts in joint_actuators(spec).items():
        limits = [x for x in (_actuator_torque(a) for a in acts) if x is not None]
        total = sum(limits) if len(limits) == len(acts) else np.inf
        jt = joints.get(j)
        if jt is not None and _is_limited(jt.actfrclimited, jt.actfrcrange):
            total = min(total, float(np.max(np.abs(jt.actfrcrange))))
        if np.isfinite(total):
            out[j] = float(total)
    return out


def _actuator_torque(act) -> float | None:
    """A servo's force limit (its ctrlrange is a position, not a torque), else :func:`motor_torque`."""
    if not is_position_servo(act):
        return motor_torque(act)
    if _is_limited(act.forcelimited, act.forcerange):
        return float(np.max(np.abs(act.forcerange))) * (abs(float(act.gear[0])) or 1.0)
    return None
