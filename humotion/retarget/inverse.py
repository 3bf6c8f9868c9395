"""Robot pose -> canonical human joint locations (the retarget scaling, inverted).

:func:`robot_pose_to_human` runs forward kinematics on a robot pose and undoes the per-limb
scaling against the canonical rest skeleton (a 1.7 m figure), so a pose authored on the robot
(e.g. a keyframe made by moving servos) becomes a constraint for the human motion model.
"""

from __future__ import annotations

import mujoco
import numpy as np

from humotion.errors import InputError
from humotion.motion.canonical import CANONICAL, CANONICAL_JOINTS
from humotion.retarget.robots import Robot, frame_type_of, load_robot
from humotion.retarget.targets import (
    J, LIMB_ROOTS, frame_pose, leg_length, nearest_mapped_ancestor, zero_pose_frames,
)


def canonical_rest_positions() -> np.ndarray:
    """(21, 3) joint locations of the canonical rest skeleton (T-pose, pelvis 0.95 m up)."""
    sk = CANONICAL
    rest = np.zeros((sk.num_joints, 3))
    for j in range(sk.num_joints):
        p = sk.parents[j]
        rest[j] = sk.offsets[j] + (rest[p] if p >= 0 else 0)
    return rest


def robot_pose_to_human(robot: Robot | str, angles: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Canonical human joint locations for a robot pose.

    Args:
        robot: a Robot or a name / MJCF path.
        angles: joint name -> angle (radians); joints not given stay at the posture keyframe
            (or 0). The base is upright, facing +x, lowest foot geom on the floor.
    Returns:
        positions (21, 3) float32 metres (z-up, floor at 0), mask (21,) bool: True for the
        joints the robot determines (its mapped frames, toes and a rigid trunk).
    Raises:
        InputError: an unknown joint or an angle outside the joint's range.
    """
    robot = robot if isinstance(robot, Robot) else load_robot(robot)
    m, cfg = robot.model, robot.config
    q = robot.posture()
    q[:3] = 0.0
    q[3:7] = (1, 0, 0, 0)
    for name, value in angles.items():
        if name not in robot.joint_names:
            raise InputError(f"unknown joint of robot {robot.name}", field=name)
        lo, hi = robot.joint_range(name)
        if m.joint(name).limited[0] and not (lo - 1e-9 <= value <= hi + 1e-9):
            raise InputError(f"angle {value:.3f} rad outside the joint range [{lo:.3f}, {hi:.3f}]", field=name)
        q[m.joint(name).qposadr[0]] = value
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    floor = _lowest_foot_point(robot, d)

    zero = zero_pose_frames(robot)
    now = {}
    for name, kind in [(t.frame, t.frame_type) for t in cfg.targets] + [(f.frame, f.frame_type) for f in cfg.feet]:
        pos, rot = frame_pose(m, d, name, frame_type_of(m, name, kind))
        now[name] = (pos - [0, 0, floor], rot)
    rest = canonical_rest_positions()
    mapped = {t.joint: t for t in cfg.targets}

    def rest_length(a, b):
        return float(np.linalg.norm(rest[J[a]] - rest[J[b]]))

    robot_leg, human_leg = leg_length(rest_length, zero, mapped)
    root_scale = robot_leg / human_leg if human_leg > 0 else zero[mapped["pelvis"].frame][0][2] / rest[0, 2]

    def rotation(joint):
        f = mapped[joint].frame
        return now[f][1] @ zero[f][1].T

    out = np.zeros((len(CANONICAL_JOINTS), 3))
    mask = np.zeros(len(CANONICAL_JOINTS), bool)
    out[0] = now[mapped["pelvis"].frame][0] / root_scale
    mask[0] = True
    for j in CANONICAL_JOINTS[1:]:
        if j not in mapped:
            continue
        a = nearest_mapped_ancestor(j, mapped)
        if j in LIMB_ROOTS:
            out[J[j]] = out[J[a]] + rotation(a) @ (rest[J[j]] - rest[J[a]])
        else:
            robot_seg = now[mapped[j].frame][0] - now[mapped[a].frame][0]
            k = np.linalg.norm(zero[mapped[j].frame][0] - zero[mapped[a].frame][0]) / max(rest_length(j, a), 1e-9)
            out[J[j]] = out[J[a]] + robot_seg / max(k, 1e-9)
        mask[J[j]] = True
    # Trunk joints the robot has no frame for: rigid with the nearest mapped ancestor.
    for j in ("spine", "chest", "neck"):
        if not mask[J[j]]:
            a = nearest_mapped_ancestor(j, mapped)
            out[J[j]] = out[J[a]] + rotation(a) @ (rest[J[j]] - rest[J[a]])
            mask[J[j]] = True
    for f in cfg.feet:
        if mask[J[f.ankle]]:
            r_foot = now[f.frame][1] @ zero[f.frame][1].T
            out[J[f.toe]] = out[J[f.ankle]] + r_foot @ (rest[J[f.toe]] - rest[J[f.ankle]])
            mask[J[f.toe]] = True
    out[~mask] = 0.0
    return out.astype(np.float32), mask


def _lowest_foot_point(robot: Robot, d: mujoco.MjData) -> float:
    """Height of the lowest point of the robot's foot geoms (box corners, sphere/capsule bottoms)."""
    from humotion.retarget.robots import collision_geoms

    m = robot.model
    low = np.inf
    for f in robot.config.feet:
        for name in f.geoms:
            for g in collision_geoms(m, name):
                low = min(low, _geom_bottom(m, d, g))
    return float(low)


def _geom_bottom(m, d, g) -> float:
    R = d.geom_xmat[g].reshape(3, 3)
    size = m.geom_size[g]
    c = d.geom_xpos[g][2]
    t = m.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return float(c - np.abs(R[2]) @ size)
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return float(c - abs(R[2, 2]) * size[1] - size[0])
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return float(c - size[0])
    return float(c - m.geom_rbound[g])
