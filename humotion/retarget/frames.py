"""A robot's frame: which way is up and forward in its MJCF, and turning it z-up, +x forward.

humotion works in a z-up, +x-forward world (a robot at rest faces +x, its left is +y). An MJCF
may be y-up or face -y. :func:`detect_frame` reads the model's up and forward axes from its
zero pose (head above feet, toes ahead of heels, left from the arm chains); the rotation
world <- model is written into the robot config as ``frame: [w, x, y, z]``, and
:func:`apply_frame` is the one place it is applied: on load, the root body of the MjSpec is
turned so the robot stands z-up facing +x with an identity free-joint quaternion, and its
contents are re-expressed in a frame so every joint angle keeps its meaning. The IK, the physics
check and the renderer all build their models from that spec.

:func:`standing_pose` finds the standing reference pose: the legs under the hips (a splayed
zero pose is brought in), each foot flat (every sole geom's lowest points at one height, toe
joints included), the knees bent forward by a given angle (a straight knee is singular: a
millimetre of pelvis height takes tenths of a radian there) and the whole-body centre of mass
over the centre of the soles.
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


@dataclass(frozen=True)
class Leg:
    """One leg for :func:`standing_pose`: body ids of its hip, knee and ankle and the foot's
    colliding geoms whose lowest points make the sole."""

    hip: int
    knee: int
    ankle: int
    sole_geoms: tuple[int, ...]
    # (body, (3,) normal in that body's frame) of the underside plane where it is found on one
    # body: the stand levels that plane, not every lowest point (:func:`standing_pose`).
    sole_plane: tuple[int, tuple[float, float, float]] | None = None


def bottom_points(model: mujoco.MjModel, d: mujoco.MjData, g: int, up: np.ndarray) -> np.ndarray:
    """(k, 3) the lowest points of geom ``g`` along ``up``: a sphere's 1, a capsule's 2 (its end
    centres minus the radius), else the 4 corners of its bounding box's face that looks down."""
    t = int(model.geom_type[g])
    R = d.geom_xmat[g].reshape(3, 3)
    if t == int(mujoco.mjtGeom.mjGEOM_SPHERE):
        return (d.geom_xpos[g] - model.geom_size[g, 0] * up)[None]
    if t == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
        ends = [d.geom_xpos[g] + s * model.geom_size[g, 1] * R[:, 2] for s in (-1, 1)]
        return np.array([e - model.geom_size[g, 0] * up for e in ends])
    c = d.geom_xpos[g] + R @ model.geom_aabb[g, :3]
    half = model.geom_aabb[g, 3:]
    k = int(np.argmax(np.abs(R.T @ up)))
    down = -np.sign((R.T @ up)[k])
    a, b = [i for i in range(3) if i != k]
    return np.array([c + R @ (half * _corner(k, down, a, sa, b, sb)) for sa in (-1, 1) for sb in (-1, 1)])


def _corner(k, sk, a, sa, b, sb) -> np.ndarray:
    """(3,) signs of a box corner: ``sk`` on axis ``k``, ``sa`` on ``a``, ``sb`` on ``b``."""
    v = np.zeros(3)
    v[k], v[a], v[b] = sk, sa, sb
    return v


SPLAY_DEG = 6.0
SOLE_PLANE_WEIGHT = 2.0  # of a foot's underside tilt (rad) in the stand's residual, against its CoM's offset / leg


def standing_pose(model: mujoco.MjModel, legs: list[Leg], up: np.ndarray, forward: np.ndarray,
                  knee_bend: float = 0.0, com_ahead: float = 0.0, base: dict[str, float] | None = None) -> dict[str, float]:
    """Joint angles (rad) of the leg joints that make the robot stand (see the module docstring).

    The root stays where ``model.qpos0`` puts it (level); both legs are solved together.

    Args:
        model: the robot (any frame; ``up`` and ``forward`` (3,) say which way is up and
            forward in it).
        legs: the two :class:`Leg`.
        knee_bend: the knees' bend (rad): the angle between thigh (hip -> knee) and shin
            (knee -> ankle), the knee ahead of the hip-ankle line; not asked of a leg whose foot
            has no joint of its own (it would tilt the foot).
        com_ahead: how far (m) ahead of the soles' centre the CoM stands (negative: behind; a
            robot whose ankles cannot hold its weight at the middle of its feet stands nearer them).
        base: ``{joint: angle}`` of other joints held so meanwhile (the arms, :func:`hanging_arms`).
    Returns:
        ``{joint: angle}`` for the joints that move from ``model.qpos0``; empty when it stands so.
    """
    from scipy.optimize import least_squares

    up = np.asarray(up, float)
    left = np.cross(up, forward)
    forward = np.cross(left, up)
    d = mujoco.MjData(model)
    joints = [j for leg in legs for j in _leg_joints(model, leg)]
    adr = np.array([int(model.jnt_qposadr[j]) for j in joints], int)
    held = {int(model.joint(n).qposadr[0]): a for n, a in (base or {}).items()}
    pos = lambda x: _pos(model, d, x, adr, held)
    lo, hi = _joint_bounds(model, joints)
    x0 = np.clip(model.qpos0[adr], lo, hi)
    root = int(model.body_rootid[legs[0].hip])
    xpos0 = pos(x0).copy()
    reach = max(np.linalg.norm(xpos0[leg.hip] - xpos0[leg.ankle]) for leg in legs)
    foot_up = {leg.ankle: d.xmat[leg.ankle].reshape(3, 3).T @ up for leg in legs  # in the ankle body
               if not spans_area(np.concatenate([bottom_points(model, d, g, up) for g in leg.sole_geoms] or
                                                [np.zeros((1, 3))]), up)}
    ankle_hinged = {leg.ankle: any(model.jnt_bodyid[j] == leg.ankle or _is_below(model, int(model.jnt_bodyid[j]), leg.ankle)
                                   for j in _leg_joints(model, leg)) for leg in legs}
    # Legs within SPLAY_DEG of vertical seen from the front are left so (a servo hip's links sit
    # off the leg's line): only a splayed zero pose is brought under the hips.
    splayed = any(abs(left @ _unit_vec(xpos0[leg.ankle] - xpos0[leg.knee])) > np.sin(np.radians(SPLAY_DEG))
                  for leg in legs)

    def residual(x):
        xpos = pos(x)
        out = []
        soles = []
        for leg in legs:
            hip, knee, ankle = xpos[leg.hip], xpos[leg.knee], xpos[leg.ankle]
            bend = _signed_bend(*pivot_points(model, d, leg), left)
            if splayed:
                out += [left @ _unit_vec(ankle - hip), left @ _unit_vec(ankle - knee)]
            if ankle_hinged[leg.ankle]:  # with the foot welded to the shin a bend would tilt it
                out.append(bend - knee_bend)
            if leg.ankle in foot_up:  # a foot that shows no sole plane (a ball) keeps its zero-pose tilt
                out += list(np.cross(d.xmat[leg.ankle].reshape(3, 3) @ foot_up[leg.ankle], up))
            pts = np.concatenate([bottom_points(model, d, g, up) for g in leg.sole_geoms] or [ankle[None]])
            if leg.sole_plane is not None:
                # The underside level: the H1's heel and toe capsules meet 11 mm above it, and
                # levelling every capsule end tilted its stand 2 deg onto the heels.
                body, normal = leg.sole_plane
                out += list(SOLE_PLANE_WEIGHT * np.cross(d.xmat[body].reshape(3, 3) @ np.asarray(normal), up))
            else:
                h = pts @ up
                out += list((h - h.mean()) / max(horizontal_extent(pts, up), 1e-3))
            soles.append(pts)
        centre = np.concatenate(soles).mean(axis=0) + com_ahead * forward
        com = d.subtree_com[root]
        out += [forward @ (com - centre) / reach, left @ (com - centre) / reach]
        return np.concatenate([out, 0.05 * (x - x0)])

    sol = least_squares(residual, x0, bounds=(lo - 1e-9, hi + 1e-9))
    return _moved(model, joints, sol.x, adr, lo, hi)


def _joint_bounds(model: mujoco.MjModel, joints) -> tuple[np.ndarray, np.ndarray]:
    """(k,) lower and upper bounds (rad) of ``joints``: their ranges, +-pi where unlimited."""
    lo = np.array([model.jnt_range[j, 0] if model.jnt_limited[j] else -np.pi for j in joints])
    hi = np.array([model.jnt_range[j, 1] if model.jnt_limited[j] else np.pi for j in joints])
    return lo, hi


def _moved(model: mujoco.MjModel, joints, x, adr, lo, hi) -> dict[str, float]:
    """``{joint: angle}`` of the solved ``x`` where it moves from ``model.qpos0``: rounded for the
    YAML, but never past a joint limit (``lo``, ``hi``) the solution sits on."""
    return {model.joint(j).name: float(np.clip(round(float(a), 4), l, h))
            for j, a, a0, l, h in zip(joints, x, model.qpos0[adr], lo, hi) if abs(a - a0) > 1e-3}


@dataclass(frozen=True)
class Arm:
    """One arm for :func:`hanging_arms`: body ids of its shoulder, elbow and wrist, the hinge
    joints that move the elbow and wrist (shoulder to forearm), and the side (+1 left, -1 right)."""

    shoulder: int
    elbow: int
    wrist: int
    joints: tuple[int, ...]
    side: int


# An upper arm further than this from hanging in the zero pose (a T-pose: within 30 deg of
# level) is let down. dm_control's humanoid holds its arms 55 deg out and forward with the elbows
# bent, on 2-DoF shoulders: let down, its posture fought every raised hand (wave 43 -> 74 mm).
HANG_DEG = 60.0
HANG_OUT_DEG = 8.0  # how far out from straight down the let-down arms hang


def hanging_arms(model: mujoco.MjModel, arms: list[Arm], up: np.ndarray, left: np.ndarray,
                 bounds: dict[str, tuple[float, float]] | None = None) -> dict[str, float]:
    """Joint angles (rad) that let the arms hang at the sides, upper arm and forearm
    :data:`HANG_OUT_DEG` out from straight down, for a model whose zero pose holds an upper arm
    more than :data:`HANG_DEG` from hanging (a T-pose: dm_control's CMU humanoids, humo20, the
    OP3, the T1); empty for one whose arms already hang or are only half raised.

    A standing reference pose with the arms out made the IK's posture pull a person's hanging
    arms up in every frame, and the self-collision pairs were judged apart with the arms out:
    the CMU's upper arms, which touch its chest when they hang, were pushed off it, and its spine
    twisted at 5 rad/s to make room. ``bounds``: joint -> (lo, hi) rad the arms stay within
    besides the joint ranges (a spring its motor cannot hold far from its rest).
    """
    from scipy.optimize import least_squares

    up, left = np.asarray(up, float), np.asarray(left, float)
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    down = lambda arm: _unit_vec(d.xpos[arm.elbow] - d.xpos[arm.shoulder]) @ -up
    if all(down(arm) >= np.cos(np.radians(HANG_DEG)) for arm in arms):
        return {}
    out = {}
    for arm in arms:
        js = list(arm.joints)
        adr = np.array([int(model.jnt_qposadr[j]) for j in js], int)
        lo, hi = _joint_bounds(model, js)
        for k, j in enumerate(js):
            b_lo, b_hi = (bounds or {}).get(model.joint(j).name, (-np.inf, np.inf))
            lo[k], hi[k] = max(lo[k], b_lo), min(hi[k], b_hi)
            if lo[k] > hi[k]:
                lo[k] = hi[k] = float(np.clip(model.qpos0[adr[k]], lo[k], hi[k]))
        x0 = np.clip(model.qpos0[adr], lo, hi)
        out_rad = np.radians(HANG_OUT_DEG)
        hang = -np.cos(out_rad) * up + np.sin(out_rad) * arm.side * left

        def residual(x):
            xpos = _pos(model, d, x, adr)
            upper = _unit_vec(xpos[arm.elbow] - xpos[arm.shoulder])
            fore = _unit_vec(xpos[arm.wrist] - xpos[arm.elbow])
            return np.concatenate([upper - hang, fore - hang, 0.05 * (x - x0)])

        sol = least_squares(residual, x0, bounds=(lo - 1e-9, hi + 1e-9))
        out.update(_moved(model, js, sol.x, adr, lo, hi))
    return out


def spans_area(pts: np.ndarray, up: np.ndarray, size: float = 0.01) -> bool:
    """True when points (k, 3) span a horizontal area (not one point, not one line) of ``size`` (m) across."""
    flat = pts - np.outer(pts @ up, up)
    flat = flat - flat.mean(axis=0)
    return len(pts) >= 3 and np.linalg.svd(flat, compute_uv=False)[1] / np.sqrt(len(pts)) > size / 4


def _pos(model, d, x, adr, held: dict[int, float] | None = None) -> np.ndarray:
    """(nbody, 3) body positions with the leg joints at ``x``, the qpos addresses in ``held`` at
    their angles (and the CoM in ``d.subtree_com``)."""
    d.qpos[:] = model.qpos0
    for i, a in (held or {}).items():
        d.qpos[i] = a
    d.qpos[adr] = x
    mujoco.mj_kinematics(model, d)
    mujoco.mj_comPos(model, d)
    return d.xpos


def _unit_vec(v) -> np.ndarray:
    return v / max(np.linalg.norm(v), 1e-9)


def horizontal_extent(pts: np.ndarray, up: np.ndarray) -> float:
    """Horizontal extent (m) of points (k, 3)."""
    flat = pts - np.outer(pts @ up, up)
    return float(np.linalg.norm(flat.max(axis=0) - flat.min(axis=0)))


def _signed_bend(hip, knee, ankle, left) -> float:
    """Angle (rad) between thigh and shin seen from the side, positive with the knee ahead of
    the hip-ankle line (atan2 of the turn about ``left``: smooth through a straight leg, where
    arccos is not)."""
    thigh, shin = _unit_vec(knee - hip), _unit_vec(ankle - knee)
    return float(np.arctan2(left @ np.cross(thigh, shin), thigh @ shin))


def knee_bend_of(model: mujoco.MjModel, d: mujoco.MjData, leg: Leg, up: np.ndarray, forward: np.ndarray) -> float:
    """The knee bend (rad, as in :func:`standing_pose`) of ``leg`` in ``d`` (kinematics done)."""
    left = np.cross(up, forward)
    return _signed_bend(*pivot_points(model, d, leg), left)


def pivot_points(model: mujoco.MjModel, d: mujoco.MjData, leg: Leg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(3,) x 3: the points the bend is measured between: the anchors of the knee's first hinge
    and of the hip's and the ankle's hinges that turn about the same axis as it (the pitch of a
    3-axis servo hip, whatever its order: the links sit off each other); a body's origin where it
    has no hinge (a foot welded to the shin)."""
    def hinges(b):
        return [j for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
                if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]

    above, b = [], int(model.body_parentid[leg.knee])
    while b > 0:
        above = hinges(b) + above
        if b == leg.hip:
            break
        b = int(model.body_parentid[b])
    knee = hinges(leg.knee)
    axis = d.xaxis[knee[0]] if knee else None

    def pitch(js, body):
        if not js:
            return d.xpos[body]
        best = max(js, key=lambda j: abs(d.xaxis[j] @ axis)) if axis is not None else js[-1]
        return d.xanchor[best]
    return pitch(above, leg.hip), pitch(knee[:1], leg.knee), pitch(hinges(leg.ankle), leg.ankle)


def _leg_joints(model, leg: Leg) -> list[int]:
    """Hinge joints from the hip down to the ankle, and those of the foot below it (toes)."""
    chain, b = [], leg.ankle
    while b > 0:
        chain.append(b)
        if b == leg.hip:
            break
        b = int(model.body_parentid[b])
    below = [c for c in range(model.nbody) if c not in chain and _is_below(model, c, leg.ankle)]
    bodies = list(reversed(chain)) + below
    return [j for b in bodies for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
            if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]


def _is_below(model, b: int, top: int) -> bool:
    while b > 0:
        if b == top:
            return True
        b = int(model.body_parentid[b])
    return False
