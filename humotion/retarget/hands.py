"""Hands that meet in the human meet on the robot: a clap, hands clasped.

Where the human's wrists come within :data:`CONTACT_FAR` of each other, the robot's wrist
targets are drawn about their midpoint to the human's separation times the forearm scale (a
robot's hands are that much smaller), fully so from :data:`CONTACT_NEAR`.

A robot's hands are not a human's, so the separation is never less than the robot's own: the
distance between its wrist frames at which its hands' collision geoms (those of each wrist
frame's body and the bodies below it) are the IK's collision margin apart, measured along the
line between the hands. A target closer than that is one the IK cannot reach (it keeps the
margin), and the arm then twists to get nearer: a G1, whose hands reach 23 cm past its wrist
frame, crossed its wrists in an X instead of clapping.

Each hand is also turned, of two ways, the one that lets the hands come closest: along the
human's forearm (a robot whose wrist frame ends its forearm: the forearms meet in a V, as a
human's do), or square to the line between the hands (long hands on a wrist joint: palms
parallel, as a human's hands bend at the wrist to clap).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from humotion.geometry import geom_points
from humotion.motion.canonical import CANONICAL_INDEX
from humotion.retarget.robots import Robot, body_of, frame_type_of

J = CANONICAL_INDEX
CONTACT_FAR, CONTACT_NEAR = 0.15, 0.06
WRISTS = ("l_wrist", "r_wrist")


@dataclass(frozen=True)
class HandShape:
    """What a robot hand occupies, seen from its wrist frame.

    Attributes:
        points: (P, 3) points of the hand's collision geoms, in the wrist frame (metres).
        radius: (P,) the radius each point stands for (a capsule's, a sphere's; 0 for corners).
        forearm: (3,) the forearm (elbow -> wrist frame) in the wrist frame, standing reference pose.
        rest: (3, 3) the wrist frame's world rotation in the standing reference pose.
        geoms: the collision geom ids the points come from.
    """

    points: np.ndarray
    radius: np.ndarray
    forearm: np.ndarray
    rest: np.ndarray
    geoms: tuple[int, ...] = ()

    def rotation(self, direction: np.ndarray) -> np.ndarray:
        """(T, 3, 3) wrist frame rotations with the forearm along ``direction`` (T, 3), turned
        from the reference pose by the least rotation (the hand targets' own rule)."""
        from humotion.retarget.targets import align_rotation

        return align_rotation(self.rest @ self.forearm, direction) @ self.rest

    def reach(self, rot: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(T,) how far the hand reaches from its wrist frame along unit ``u`` (T, 3) when the
        frame has rotations ``rot`` (T, 3, 3)."""
        along = np.einsum("tij,pj,ti->tp", rot, self.points, u)
        return (along + self.radius).max(axis=1)


def hand_shapes(robot: Robot) -> tuple[HandShape, HandShape] | None:
    """The left and right :class:`HandShape` of ``robot`` (computed once per robot), or None when
    the config maps no wrists, no elbows, or a wrist has no collision geom."""
    if "_hand_shapes" not in robot.__dict__:
        robot.__dict__["_hand_shapes"] = _hand_shapes(robot)
    return robot.__dict__["_hand_shapes"]


def _hand_shapes(robot: Robot) -> tuple[HandShape, HandShape] | None:
    from humotion.retarget.targets import frame_pose

    m, cfg = robot.model, robot.config
    names = {t.joint for t in cfg.targets}
    if not all(j in names for j in ("l_wrist", "r_wrist", "l_elbow", "r_elbow")):
        return None
    d = mujoco.MjData(m)
    q = robot.reference_qpos  # as the targets' zero pose frames: base at the origin, facing +x
    q[:3] = 0.0
    q[3:7] = (1, 0, 0, 0)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    shapes = []
    for side in "lr":
        wrist, elbow = cfg.target(f"{side}_wrist"), cfg.target(f"{side}_elbow")
        kind = frame_type_of(m, wrist.frame, wrist.frame_type)
        pos, rot = frame_pose(m, d, wrist.frame, kind)
        elbow_pos = frame_pose(m, d, elbow.frame, frame_type_of(m, elbow.frame, elbow.frame_type))[0]
        below = _subtree(m, body_of(m, wrist.frame, kind))
        pts, radii = [], []
        geoms = tuple(g for g in range(m.ngeom)
                      if m.geom_bodyid[g] in below and (m.geom_contype[g] or m.geom_conaffinity[g]))
        for g in geoms:
            local, r = geom_points(m, g)
            world = local @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
            pts.append((world - pos) @ rot)
            radii.append(np.full(len(local), r))
        if not pts:
            return None
        shapes.append(HandShape(np.concatenate(pts), np.concatenate(radii), rot.T @ (pos - elbow_pos), rot, geoms))
    return shapes[0], shapes[1]


def hands_apart(robot: Robot, qpos: np.ndarray) -> float | None:
    """The distance (m) between the robot's hands' collision geoms at ``qpos`` (nq,), negative
    where they overlap; None when the robot has no hand shapes (:func:`hand_shapes`)."""
    hands = hand_shapes(robot)
    if hands is None:
        return None
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    far = 1.0
    return float(min(mujoco.mj_geomDistance(m, d, a, b, far, None) for a in hands[0].geoms for b in hands[1].geoms))


def _subtree(m: mujoco.MjModel, root: int) -> set[int]:
    out = {root}
    for b in range(root + 1, m.nbody):  # MuJoCo orders bodies parents first
        if m.body_parentid[b] in out:
            out.add(b)
    return out


def keep_hand_contact(pos: dict[str, np.ndarray], dirs: dict[str, np.ndarray], p: np.ndarray, scale: float,
                      hands: tuple[HandShape, HandShape] | None = None, margin: float = 0.0) -> None:
    """Bring the robot's wrist targets together where the human's wrists are close.

    Args:
        pos: joint -> (T, 3) robot targets; the wrists' are changed in place.
        dirs: joint -> (T, 3) the direction each hand target's forearm points (the human's
            elbow -> wrist); the wrists' are changed in place where a hand is turned.
        p: (T, 21, 3) human positions.
        scale: the forearm scale (robot / human).
        hands: the robot's hands (:func:`hand_shapes`); None keeps the scaled human separation.
        margin: the distance (m) the IK keeps between the hands' geoms.
    """
    if "l_wrist" not in pos or "r_wrist" not in pos:
        return
    rel = p[:, J["l_wrist"]] - p[:, J["r_wrist"]]
    dist = np.linalg.norm(rel, axis=1)
    w = np.clip((CONTACT_FAR - dist) / (CONTACT_FAR - CONTACT_NEAR), 0.0, 1.0)
    near = w > 0
    if not near.any():
        return
    u = rel[near] / np.maximum(dist[near], 1e-9)[:, None]
    sep = scale * dist[near]
    if hands is not None and "l_wrist" in dirs and "r_wrist" in dirs:
        sep = np.maximum(sep, _turn_hands(dirs, near, u, w[near], hands, margin))
    mid = 0.5 * (pos["l_wrist"][near] + pos["r_wrist"][near])
    wn = w[near, None]
    for joint, sign in (("l_wrist", 0.5), ("r_wrist", -0.5)):
        pos[joint][near] = (1 - wn) * pos[joint][near] + wn * (mid + sign * sep[:, None] * u)


def _turn_hands(dirs, near, u, w, hands, margin) -> np.ndarray:
    """Turn the hands (``dirs`` at ``near``) the way that lets them come closest, eased in by
    ``w``; return the separation (K,) of the wrist frames at which they are ``margin`` apart."""
    options = []
    for turn in (False, True):
        turned = {}
        for joint in WRISTS:
            f = dirs[joint][near]
            if turn:
                square = f - np.sum(f * u, axis=1, keepdims=True) * u
                ok = np.linalg.norm(square, axis=1, keepdims=True) > 1e-6 * np.linalg.norm(f, axis=1, keepdims=True)
                f = np.where(ok, (1 - w[:, None]) * f + w[:, None] * square, f)
            turned[joint] = f
        gap = (hands[0].reach(hands[0].rotation(turned["l_wrist"]), -u)
               + hands[1].reach(hands[1].rotation(turned["r_wrist"]), u) + margin)
        options.append((gap, turned))
    (gap_a, along), (gap_b, square) = options
    pick = gap_b < gap_a
    for joint in WRISTS:
        dirs[joint][near] = np.where(pick[:, None], square[joint], along[joint])
    return np.where(pick, gap_b, gap_a)
