"""A robot's frame: which way is up and forward in its MJCF, and turning it z-up, +x forward.

humotion works in a z-up, +x-forward world (a robot at rest faces +x, its left is +y). An MJCF
may be y-up or face -y. :func:`detect_frame` reads the model's up and forward axes from its
zero pose (head above feet, toes ahead of heels, left from the arm chains); the rotation
world <- model is written into the robot config as ``frame: [w, x, y, z]``, and
:func:`apply_frame` is the one place it is applied: on load, the root body of the MjSpec is
turned so the robot stands z-up facing +x with an identity free-joint quaternion, and its
contents are re-expressed in a frame so every joint angle keeps its meaning. The IK, the physics
check and the renderer all build their models from that spec.

:func:`standing_pose` finds a standing reference pose for a model whose zero pose does not
stand (legs splayed, toes below the heels): legs vertical under the hips, soles level.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from humotion.errors import ConfigError

_FREE = mujoco.mjtJoint.mjJNT_FREE


@dataclass(frozen=True)
class Frame:
    """Axes of the model frame (unit (3,) vectors in model coordinates) and the rotation.

    Attributes:
        up, forward, left: the robot's up, facing and left directions in the model frame.
        rotation: (3, 3) world <- model (rows: forward, left, up).
        evidence: how forward was decided ("feet": toes ahead of heels, "names": left/right names).
    """

    up: np.ndarray
    forward: np.ndarray
    left: np.ndarray
    rotation: np.ndarray
    evidence: str

    @property
    def quat(self) -> np.ndarray:
        """(4,) wxyz quaternion of :attr:`rotation`."""
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, self.rotation.reshape(-1))
        return q

    @property
    def is_identity(self) -> bool:
        return bool(np.allclose(self.rotation, np.eye(3), atol=1e-6))


def snap_axis(v: np.ndarray, tolerance_deg: float = 20.0) -> np.ndarray:
    """``v`` normalised, replaced by the nearest signed coordinate axis when within the tolerance."""
    v = np.asarray(v, float) / np.linalg.norm(v)
    k = int(np.argmax(np.abs(v)))
    if abs(v[k]) >= np.cos(np.radians(tolerance_deg)):
        axis = np.zeros(3)
        axis[k] = np.sign(v[k])
        return axis
    return v


def frame_from_axes(up, forward, evidence: str) -> Frame:
    """A :class:`Frame` from an up and a (roughly horizontal) forward direction, model frame."""
    up = snap_axis(up)
    forward = np.asarray(forward, float) - np.dot(forward, up) * up
    if np.linalg.norm(forward) < 1e-9:
        raise ConfigError("cannot tell which way the robot faces: its forward direction is vertical", field="frame")
    forward = snap_axis(forward)
    forward = forward - np.dot(forward, up) * up
    forward /= np.linalg.norm(forward)
    left = np.cross(up, forward)
    return Frame(up=up, forward=forward, left=left, rotation=np.stack([forward, left, up]), evidence=evidence)


def detect_frame(head: np.ndarray, feet: np.ndarray, toe_direction: np.ndarray | None,
                 left_hint: np.ndarray | None) -> Frame:
    """The robot's frame from its zero pose.

    Args:
        head: (3,) highest point of the head chain, model frame.
        feet: (2, 3) lowest points of the two leg chains.
        toe_direction: (3,) mean heel -> toe direction of the feet, or None where the feet give
            none (spheres, symmetric feet).
        left_hint: (3,) direction from the right-named to the left-named arm (names as hints),
            used only when the feet give no forward direction.
    Raises:
        ConfigError: neither the feet nor the names tell the facing.
    """
    up = np.asarray(head, float) - np.mean(feet, axis=0)
    up = snap_axis(up)
    if toe_direction is not None:
        return frame_from_axes(up, toe_direction, "feet")
    if left_hint is None:
        raise ConfigError("cannot tell which way the robot faces: its feet have no toes and its arms no "
                          "left/right names; give `frame: [w, x, y, z]` (world <- model) in the config",
                          field="frame")
    left = np.asarray(left_hint, float) - np.dot(left_hint, up) * up
    return frame_from_axes(up, np.cross(left, up), "names")


def _quat_mul(a, b) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _quat_conj(q) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]], float)


def _rotate(q, v) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, float), np.asarray(q, float))
    return out


def apply_frame(spec: mujoco.MjSpec, root_name: str, quat) -> mujoco.MjsFrame:
    """Turn the robot in ``spec`` (in place) by ``quat`` (wxyz, world <- model) at its root.

    The root body gets the world orientation (identity free-joint quaternion = standing,
    facing +x); everything it holds is moved into a frame carrying the old orientation turned
    by ``quat``, so the kinematic tree below is unchanged. A root without a free joint gets one
    (keyframes then gain the 7 base coordinates). Keyframes' base poses are turned too.

    Returns:
        The frame inside the root that carries the model's old root frame: anything added to
        the root body later with coordinates in the MJCF's root frame (a config's sites) must
        be put in it (``element.set_frame(frame)``).
    """
    quat = np.asarray(quat, float) / np.linalg.norm(quat)
    root = spec.body(root_name)
    if root is None:
        raise ConfigError(f"no body `{root_name}` in the MJCF", field="root_body")
    model = spec.compile()
    rid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root_name)
    q0 = model.body_quat[rid].copy()
    turned = _quat_mul(quat, q0)  # the root's old frame, seen from the new world
    children = [*root.bodies, *root.geoms, *root.sites, *root.cameras, *root.lights, *root.frames,
                *(j for j in root.joints if j.type != _FREE)]
    inner = root.add_frame(quat=turned)
    for element in children:
        element.set_frame(inner)
    if root.explicitinertial:
        root.ipos = _rotate(turned, root.ipos)
        root.iquat = _quat_mul(turned, root.iquat)
    had_free = any(j.type == _FREE for j in root.joints)
    root.pos = _rotate(quat, model.body_pos[rid])
    root.quat = [1.0, 0.0, 0.0, 0.0]
    root.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    if not had_free:
        root.add_freejoint(name=f"{root_name}_free")
    for key in spec.keys:
        qpos = np.asarray(key.qpos, float)
        if not had_free:
            key.qpos = np.concatenate([root.pos, [1.0, 0.0, 0.0, 0.0], qpos]) if len(qpos) else qpos
        elif len(qpos) >= 7:
            qpos[:3] = _rotate(quat, qpos[:3])
            qpos[3:7] = _quat_mul(_quat_mul(quat, qpos[3:7]), _quat_conj(turned))
            key.qpos = qpos
    return inner


def standing_pose(model: mujoco.MjModel, legs, up: np.ndarray, *, max_tilt_deg: float = 6.0) -> dict[str, float]:
    """Joint angles (rad) that make the legs stand: each ankle under its hip, each sole level.

    Args:
        model: the robot (any frame; ``up`` says which way is up in it).
        legs: per leg, ``(hip_body, knee_body, ankle_body, sole_normal)``: body ids and the
            sole's normal (3,) in the ankle body's frame, or None for a foot with no flat sole.
        up: (3,) up direction in the model frame.
        max_tilt_deg: shins within this angle of vertical and soles within it of level count as
            standing already (the thigh is not asked: a servo hip's links sit off the leg's line).
    Returns:
        ``{joint: angle}`` for the leg joints that must move; empty when the zero pose stands.
    """
    from scipy.optimize import least_squares

    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    if all(_leg_tilt(model, d, leg, up) <= np.radians(max_tilt_deg) for leg in legs):
        return {}
    out: dict[str, float] = {}
    for leg in legs:
        joints = _leg_joints(model, leg[0], leg[2])
        adr = [int(model.jnt_qposadr[j]) for j in joints]
        lo = np.array([model.jnt_range[j, 0] if model.jnt_limited[j] else -np.pi for j in joints])
        hi = np.array([model.jnt_range[j, 1] if model.jnt_limited[j] else np.pi for j in joints])
        x0 = np.clip(model.qpos0[adr], lo, hi)

        def residual(x, leg=leg, adr=adr):
            d.qpos[:] = model.qpos0
            d.qpos[adr] = x
            mujoco.mj_kinematics(model, d)
            return np.concatenate([_leg_residual(model, d, leg, up), 0.05 * x])

        sol = least_squares(residual, x0, bounds=(lo - 1e-9, hi + 1e-9))
        for j, angle in zip(joints, sol.x):
            if abs(angle - model.qpos0[model.jnt_qposadr[j]]) > 1e-3:
                out[model.joint(j).name] = round(float(angle), 4)
    return out


def _leg_joints(model, hip: int, ankle: int) -> list[int]:
    chain, b = [], ankle
    while b > 0:
        chain.append(b)
        if b == hip:
            break
        b = int(model.body_parentid[b])
    return [j for b in reversed(chain) for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
            if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]


def _sideways(d, a: int, b: int, up) -> np.ndarray:
    """(3,) horizontal part of the unit direction from body ``a`` to body ``b``."""
    drop = d.xpos[b] - d.xpos[a]
    return (drop - np.dot(drop, up) * up) / max(np.linalg.norm(drop), 1e-9)


def _sole_tilt(d, ankle: int, normal, up) -> np.ndarray:
    """(3,) sole normal x up (zero when level; none for a foot without a flat sole)."""
    if normal is None:
        return np.zeros(3)
    return np.cross(d.xmat[ankle].reshape(3, 3) @ normal, up)


def _leg_residual(model, d, leg, up) -> np.ndarray:
    hip, knee, ankle, normal = leg
    return np.concatenate([_sideways(d, hip, ankle, up), _sideways(d, knee, ankle, up),
                           _sole_tilt(d, ankle, normal, up)])


def _leg_tilt(model, d, leg, up) -> float:
    _, knee, ankle, normal = leg
    shin = np.linalg.norm(_sideways(d, knee, ankle, up))
    sole = np.linalg.norm(_sole_tilt(d, ankle, normal, up))
    return float(np.arcsin(np.clip(max(shin, sole), 0.0, 1.0)))
