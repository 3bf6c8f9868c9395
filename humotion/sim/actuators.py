"""Position servos for an MJCF that has none (e.g. the Unitree G1 in ../shared/robots).

The physics check plays a plan on position servos. A robot whose MJCF defines no actuators
gets one ``<position>`` actuator per hinge joint through :class:`mujoco.MjSpec`, with gains and
force limits from the robot config, or, failing that, scaled with the robot's mass.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

from humotion.errors import ConfigError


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
    return [
        j.name
        for j in spec.joints
        if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE) and j.name
    ]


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
    limited = {jt.name: jt.limited == mujoco.mjtLimited.mjLIMITED_TRUE or (
        jt.limited == mujoco.mjtLimited.mjLIMITED_AUTO and jt.range[1] > jt.range[0]) for jt in spec.joints}
    names = []
    for j in joints:
        if not (kp_j[j] > 0 and np.isfinite(kp_j[j])):
            raise ConfigError(f"kp must be positive, got {kp_j[j]}", field=j)
        if not force_j[j] > 0:
            raise ConfigError(f"force limit must be positive, got {force_j[j]}", field=j)
        act = spec.add_actuator(name=f"{j}_act", target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=kp_j[j], kv=max(kv_j[j], 0.0), inheritrange=limited.get(j, False))
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-force_j[j], force_j[j]])
        names.append(act.name)
    return names
