"""Rig BVH: a canonical human Motion as a rotation-driven skeleton that animates a rig.

:func:`write_rig_bvh` fits rigid bones to joint locations and writes a BVH an animation tool
(Blender, MotionBuilder) drives a rig with: fixed bone OFFSETs, three rotation channels per
joint (``Zrotation Xrotation Yrotation``, R = Rz @ Rx @ Ry, degrees), and the root's
translation. humotion's own BVH reader (:func:`humotion.motion.bvh.read_bvh`) reads it back.

The rig (:func:`build_rig`): one BVH joint per canonical joint, plus a socket joint for each
extra child of a joint with several (``LeftHipJoint`` / ``RightHipJoint`` under the pelvis,
``LeftShoulder`` / ``RightShoulder`` -- the clavicles -- under the chest). A socket sits at its
parent joint and aims its bone at the child, so the hips and shoulders need not keep their
places relative to the spine. Bone lengths are the median over frames of each joint's
distance to its parent; the rest pose points the bones along the canonical rest offsets (a
T-pose: arms along +-y, legs down).

The fit, per frame, parents before children (:func:`world_rotations`):

* a joint with several children (pelvis, chest) takes the Kabsch rotation of its children's
  rest frame onto where they are, turned so its first child (spine, neck) lies on its bone;
* a joint or socket with one child turns by the smallest rotation that points its bone at the
  child, relative to its parent (no twist of its own: joint locations do not determine twist);
* a leaf joint (head, toes, hands) keeps its parent's rotation; an End Site half its bone's
  length gives it a bone to show.

Bones are aimed from where the rig has put their joint, so where the source's bone lengths
hold (mocap, any rigid skeleton) the file reads back within 0.01 mm, and where they change (a
synthesized motion) each joint is off by about its own bone's change, not by the sum along
its chain.

Joint names are the Mixamo-style names of ``JOINT_MAPS["generic"]`` in
:mod:`humotion.motion.canonical`, so any reader of that map (``humotion inspect``, ``plan``,
:func:`humotion.load_motion`) maps the file back onto the canonical skeleton. The hands are
``LeftHandMiddle1`` / ``RightHandMiddle1`` (Mixamo's knuckle joints) unless that map names
them. Frames: the file is y-up, figure facing +Z, metres: ours (x, y, z) = file (Z, X, Y).
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humotion.errors import InputError
from humotion.fileio import atomic_write
from humotion.motion.canonical import CANONICAL, JOINT_MAPS, to_canonical
from humotion.motion.motion import Motion
from humotion.motion.rotations import Y_UP_TO_Z_UP

# Canonical joints the generic map does not name; the map wins once it names them.
_HAND_NAMES = {"l_hand": "LeftHandMiddle1", "r_hand": "RightHandMiddle1"}
BVH_NAMES: dict[str, str] = {**_HAND_NAMES, **JOINT_MAPS["generic"]}  # canonical joint -> BVH joint name
# Socket joints, by the canonical child they aim at (CMU-BVH hip joints, Mixamo clavicles).
SOCKET_NAMES = {"l_hip": "LeftHipJoint", "r_hip": "RightHipJoint", "l_shoulder": "LeftShoulder",
                "r_shoulder": "RightShoulder"}
_MULTI_CHILD_ITERATIONS = 4


@dataclass(frozen=True)
class RigJoint:
    """One joint of the BVH rig.

    Attributes:
        name: BVH joint name.
        parent: index of the parent rig joint, -1 for the root.
        at: canonical joint it sits at (a socket sits at its parent's).
        aims: canonical joints its bone points to (several: a fitted frame; none: a leaf).
        socket: True for a socket joint (no canonical joint of its own).
    """

    name: str
    parent: int
    at: int
    aims: tuple[int, ...]
    socket: bool = False


def write_rig_bvh(motion: Motion, path) -> Path:
    """Write ``motion`` as a rotation-driven rig BVH, atomically.

    Args:
        motion: a human Motion (any skeleton that maps onto the canonical one), positions
            (T, J, 3) metres, z-up. Joints missing in every frame are left out; a joint missing
            in only some frames is an error (fill it first).
        path: the .bvh file to write.
    Returns:
        the path written.
    Raises:
        InputError: a joint missing in some frames, or kept while its parent is missing.
    """
    text = rig_bvh_text(motion)
    atomic_write(path, lambda f: f.write(text), mode="w")
    return Path(path)


def rig_bvh_text(motion: Motion) -> str:
    """The text of :func:`write_rig_bvh`."""
    motion = to_canonical(motion)
    kept = kept_joints(motion)
    pos = motion.positions.astype(np.float64)
    rig = build_rig(kept)
    offsets = rest_offsets(pos, kept)
    world = world_rotations(pos, offsets, rig)
    return _bvh_text(pos[:, 0], offsets, _local_rotations(world, rig), rig, motion.fps)


def kept_joints(motion: Motion) -> np.ndarray:
    """(21,) bool: canonical joints known in every frame (written), the rest missing in all (left out)."""
    known = motion.mask
    kept = known.all(axis=0)
    partial = known.any(axis=0) & ~kept
    if partial.any():
        j = int(np.argmax(partial))
        raise InputError(f"joint is missing in {int((~known[:, j]).sum())} of {motion.num_frames} frames; "
                         "a rig BVH needs it in all frames or none (fill the gaps first)",
                         path=motion.source or None, field=CANONICAL.names[j])
    if not kept[0]:
        raise InputError("the pelvis (root) is missing", path=motion.source or None, field="pelvis")
    for j in np.flatnonzero(kept):
        p = CANONICAL.parents[j]
        if p >= 0 and not kept[p]:
            raise InputError(f"joint is known but its parent {CANONICAL.names[p]} is missing",
                             path=motion.source or None, field=CANONICAL.names[j])
    return kept


def _children(j: int, kept: np.ndarray) -> list[int]:
    return [c for c in CANONICAL.children(j) if kept[c]]


def build_rig(kept: np.ndarray) -> list[RigJoint]:
    """The rig's joints in BVH (depth-first) order for the kept (21,) canonical joints."""
    rig: list[RigJoint] = []

    def add(j: int, parent: int) -> None:
        kids = _children(j, kept)
        rig.append(RigJoint(BVH_NAMES[CANONICAL.names[j]], parent, j, tuple(kids)))
        me = len(rig) - 1
        for n, c in enumerate(kids):
            if n == 0:  # the first child hangs on the joint itself, the others on sockets
                add(c, me)
                continue
            name = SOCKET_NAMES.get(CANONICAL.names[c], BVH_NAMES[CANONICAL.names[c]] + "Socket")
            rig.append(RigJoint(name, me, j, (c,), socket=True))
            add(c, len(rig) - 1)

    add(0, -1)
    return rig


def rest_offsets(pos: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """Rest offsets of the rig's bones.

    Args:
        pos: (T, 21, 3) canonical joint locations, metres.
        kept: (21,) bool joints to fit.
    Returns:
        (21, 3) rest offset of each joint from its canonical parent (0 for the root and for
        joints left out), metres, z-up: the median length along the canonical rest direction,
        or, for the children of a joint with several, along their fitted rigid frame.
    """
    offsets = np.zeros((CANONICAL.num_joints, 3))
    for j in np.flatnonzero(kept):
        kids = _children(j, kept)
        if not kids:
            continue
        vectors = pos[:, kids] - pos[:, j, None]
        canonical = CANONICAL.offsets[kids].astype(np.float64)
        directions = _unit(_rigid_children(vectors, canonical) if len(kids) > 1 else canonical)
        offsets[kids] = np.median(np.linalg.norm(vectors, axis=-1), axis=0)[:, None] * directions
    return offsets


def _rigid_children(vectors: np.ndarray, canonical: np.ndarray) -> np.ndarray:
    """(C, 3) rigid rest vectors best fitting (T, C, 3) joint-to-child vectors under a rotation
    per frame (alternating least squares), turned to face like ``canonical`` (C, 3)."""
    rest = vectors[0]
    for _ in range(_MULTI_CHILD_ITERATIONS):
        R = kabsch(rest, vectors)
        rest = np.einsum("tji,tcj->ci", R, vectors) / len(vectors)  # mean of R^T v: the LS optimum
    return rest @ kabsch(rest, canonical[None])[0].T


def world_rotations(pos: np.ndarray, offsets: np.ndarray, rig: list[RigJoint]) -> np.ndarray:
    """World rotation of each rig joint per frame (see the module doc).

    Args:
        pos: (T, 21, 3) joint locations; offsets: (21, 3) from :func:`rest_offsets`;
        rig: from :func:`build_rig`.
    Returns:
        (T, len(rig), 3, 3) rotations, rest pose -> frame, z-up.
    """
    world = np.empty((pos.shape[0], len(rig), 3, 3))
    placed = pos.copy()  # where the rig puts each canonical joint
    for r, joint in enumerate(rig):
        parent = world[:, joint.parent] if joint.parent >= 0 else np.broadcast_to(np.eye(3), world[:, r].shape)
        if joint.parent >= 0 and not joint.socket:
            placed[:, joint.at] = placed[:, rig[joint.parent].at] + parent @ offsets[joint.at]
        aims, here = list(joint.aims), placed[:, joint.at]
        if len(aims) > 1:
            fit = kabsch(offsets[aims], pos[:, aims] - here[:, None])
            world[:, r] = swing(fit @ offsets[aims[0]], pos[:, aims[0]] - here) @ fit
        elif aims:
            world[:, r] = swing(parent @ _unit(offsets[aims[0]]), pos[:, aims[0]] - here) @ parent
        else:
            world[:, r] = parent
    return world


def kabsch(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Rotations best taking rest vectors onto target vectors.

    Args:
        rest: (C, 3); target: (T, C, 3).
    Returns:
        (T, 3, 3) proper rotations R minimising sum_c |R rest_c - target_c|^2.
    """
    H = np.einsum("ci,tcj->tij", rest, target)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)))
    D = np.broadcast_to(np.eye(3), H.shape).copy()
    D[:, 2, 2] = np.where(d == 0, 1.0, d)
    return np.swapaxes(Vt, -1, -2) @ D @ np.swapaxes(U, -1, -2)


def swing(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotations taking direction a onto direction b.

    Args:
        a, b: (T, 3) vectors (any length; a zero b keeps a where it is).
    Returns:
        (T, 3, 3) rotations.
    """
    from scipy.spatial.transform import Rotation

    a, b = _unit(a), _unit(b)
    b = np.where(np.linalg.norm(b, axis=-1, keepdims=True) > 0, b, a)
    axis = np.cross(a, b)
    sin, cos = np.linalg.norm(axis, axis=-1), np.einsum("ti,ti->t", a, b)
    # Opposite directions: any axis perpendicular to a does.
    other = np.where(np.abs(a[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    axis = np.where((sin < 1e-12)[:, None], np.cross(a, other), axis)
    return Rotation.from_rotvec(_unit(axis) * np.arctan2(sin, cos)[:, None]).as_matrix()


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 1e-12)


def _local_rotations(world: np.ndarray, rig: list[RigJoint]) -> np.ndarray:
    """(T, R, 3, 3) rotation of each rig joint relative to its parent (the root's is its world one)."""
    local = world.copy()
    for r, joint in enumerate(rig):
        if joint.parent >= 0:
            local[:, r] = np.swapaxes(world[:, joint.parent], -1, -2) @ world[:, r]
    return local


def euler_zxy_degrees(R: np.ndarray) -> np.ndarray:
    """(T, 3) angles (z, x, y) in degrees with R = Rz @ Rx @ Ry, unwrapped over frames so a
    curve never jumps by 360 degrees, for (T, 3, 3) rotations R."""
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal lock: the angles still compose to R
        angles = Rotation.from_matrix(R).as_euler("ZXY", degrees=True)
    return np.unwrap(angles, period=360.0, axis=0)


def _bvh_text(root: np.ndarray, offsets: np.ndarray, local: np.ndarray, rig: list[RigJoint], fps: float) -> str:
    M = Y_UP_TO_Z_UP  # ours = M @ file, so file = M.T @ ours and R_file = M.T @ R @ M
    file_offsets = offsets @ M
    file_local = M.T[None, None] @ local @ M[None, None]
    rest_root = np.array([0.0, np.median(root[:, 2]), 0.0])
    out = io.StringIO()
    out.write("HIERARCHY\n")
    depth = [0] * len(rig)
    for r, joint in enumerate(rig):
        if r:
            depth[r] = depth[joint.parent] + 1
            # close the joints above that are not this one's ancestors
            for d in range(depth[r - 1], depth[r] - 1, -1):
                out.write("  " * d + "}\n")
        pad = "  " * depth[r]
        off = rest_root if r == 0 else np.zeros(3) if joint.socket else file_offsets[joint.at]
        out.write(f"{pad}{'ROOT' if r == 0 else 'JOINT'} {joint.name}\n{pad}{{\n")
        out.write(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}\n")
        position = "Xposition Yposition Zposition " if r == 0 else ""
        out.write(f"{pad}  CHANNELS {6 if r == 0 else 3} {position}Zrotation Xrotation Yrotation\n")
        if not joint.aims:
            end = 0.5 * file_offsets[joint.at]
            out.write(f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {end[0]:.6f} {end[1]:.6f} {end[2]:.6f}\n{pad}  }}\n")
    for d in range(depth[-1], -1, -1):
        out.write("  " * d + "}\n")
    out.write(f"MOTION\nFrames: {len(root)}\nFrame Time: {1.0 / fps:.8f}\n")
    columns = [root @ M] + [euler_zxy_degrees(file_local[:, r]) for r in range(len(rig))]
    np.savetxt(out, np.concatenate(columns, axis=1), fmt="%.6f")
    return out.getvalue()
