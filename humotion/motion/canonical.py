"""The canonical human skeleton every source is mapped onto for learning and retargeting.

21 joints, in this order (index: name):

====  ==========  ==============================================
  0   pelvis      centre between the hips (the root)
  1   spine       lower back / top of lumbar spine
  2   chest       thorax, base of the neck chain
  3   neck        base of the head
  4   head        head joint (not the head top)
  5   l_shoulder  6 l_elbow   7 l_wrist
  8   r_shoulder  9 r_elbow  10 r_wrist
 11   l_hip      12 l_knee   13 l_ankle  14 l_toe (ball of the foot)
 15   r_hip      16 r_knee   17 r_ankle  18 r_toe
 19   l_hand     20 r_hand   (hand centre / knuckles; missing where the source has none)
====  ==========  ==============================================

``l_`` is the figure's own left (+y when it faces +x). A source joint map names, for each
canonical joint, the source joint it takes; a canonical joint with no source joint is
marked missing in the Motion mask, never invented.
"""

from __future__ import annotations

import numpy as np

from humotion.errors import InputError
from humotion.motion.motion import Motion
from humotion.motion.skeleton import Skeleton

CANONICAL_JOINTS: tuple[str, ...] = (
    "pelvis", "spine", "chest", "neck", "head",
    "l_shoulder", "l_elbow", "l_wrist",
    "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "l_toe",
    "r_hip", "r_knee", "r_ankle", "r_toe",
    "l_hand", "r_hand",
)
_PARENT_NAMES = {
    "pelvis": None, "spine": "pelvis", "chest": "spine", "neck": "chest", "head": "neck",
    "l_shoulder": "chest", "l_elbow": "l_shoulder", "l_wrist": "l_elbow",
    "r_shoulder": "chest", "r_elbow": "r_shoulder", "r_wrist": "r_elbow",
    "l_hip": "pelvis", "l_knee": "l_hip", "l_ankle": "l_knee", "l_toe": "l_ankle",
    "r_hip": "pelvis", "r_knee": "r_hip", "r_ankle": "r_knee", "r_toe": "r_ankle",
    "l_hand": "l_wrist", "r_hand": "r_wrist",
}
# Rest offsets of a 1.7 m figure facing +x, metres (used where a source gives no rest pose).
_REST = {
    "pelvis": (0, 0, 0.95), "spine": (0, 0, 0.12), "chest": (0, 0, 0.20), "neck": (0, 0, 0.22),
    "head": (0, 0, 0.10),
    "l_shoulder": (0, 0.18, 0.17), "l_elbow": (0, 0.28, 0), "l_wrist": (0, 0.25, 0),
    "r_shoulder": (0, -0.18, 0.17), "r_elbow": (0, -0.28, 0), "r_wrist": (0, -0.25, 0),
    "l_hip": (0, 0.09, -0.06), "l_knee": (0, 0, -0.42), "l_ankle": (0, 0, -0.41), "l_toe": (0.13, 0, -0.07),
    "r_hip": (0, -0.09, -0.06), "r_knee": (0, 0, -0.42), "r_ankle": (0, 0, -0.41), "r_toe": (0.13, 0, -0.07),
    "l_hand": (0, 0.08, 0), "r_hand": (0, -0.08, 0),
}
CANONICAL_INDEX: dict[str, int] = {n: i for i, n in enumerate(CANONICAL_JOINTS)}  # joint name -> index

CANONICAL = Skeleton(
    names=CANONICAL_JOINTS,
    parents=np.array([-1 if _PARENT_NAMES[n] is None else CANONICAL_JOINTS.index(_PARENT_NAMES[n]) for n in CANONICAL_JOINTS]),
    offsets=np.array([_REST[n] for n in CANONICAL_JOINTS], np.float32),
)
# Left/right pairs, for mirroring augmentation and symmetry checks.
MIRROR = tuple(CANONICAL_JOINTS.index(n.replace("l_", "#").replace("r_", "l_").replace("#", "r_")) for n in CANONICAL_JOINTS)

# Canonical joint -> source joint name, per source skeleton.
JOINT_MAPS: dict[str, dict[str, str]] = {
    "bandai": {
        "pelvis": "Hips", "spine": "Spine", "chest": "Chest", "neck": "Neck", "head": "Head",
        "l_shoulder": "UpperArm_L", "l_elbow": "LowerArm_L", "l_wrist": "Hand_L",
        "r_shoulder": "UpperArm_R", "r_elbow": "LowerArm_R", "r_wrist": "Hand_R",
        "l_hip": "UpperLeg_L", "l_knee": "LowerLeg_L", "l_ankle": "Foot_L", "l_toe": "Toes_L",
        "r_hip": "UpperLeg_R", "r_knee": "LowerLeg_R", "r_ankle": "Foot_R", "r_toe": "Toes_R",
    },
    # CMU benchmark joint indices as names "j<i>" (see humotion.motion.cmu).
    "cmu": {
        "pelvis": "j0", "spine": "j14", "chest": "j15", "neck": "j17", "head": "j18",
        "l_shoulder": "j21", "l_elbow": "j22", "l_wrist": "j23", "l_hand": "j25",
        "r_shoulder": "j30", "r_elbow": "j31", "r_wrist": "j32", "r_hand": "j34",
        "l_hip": "j2", "l_knee": "j3", "l_ankle": "j4", "l_toe": "j5",
        "r_hip": "j8", "r_knee": "j9", "r_ankle": "j10", "r_toe": "j11",
    },
    # Human3.6M 32-joint layout as distributed by VideoPose3D (names "j<i>").
    "h36m": {
        "pelvis": "j0", "spine": "j12", "chest": "j13", "neck": "j14", "head": "j15",
        "l_shoulder": "j17", "l_elbow": "j18", "l_wrist": "j19", "l_hand": "j22",
        "r_shoulder": "j25", "r_elbow": "j26", "r_wrist": "j27", "r_hand": "j30",
        "l_hip": "j6", "l_knee": "j7", "l_ankle": "j8", "l_toe": "j9",
        "r_hip": "j1", "r_knee": "j2", "r_ankle": "j3", "r_toe": "j4",
    },
    # Common BVH conventions (Mixamo / CMU-BVH / generic): tried by name when no map is given.
    "generic": {
        "pelvis": "Hips", "spine": "Spine", "chest": "Spine1", "neck": "Neck", "head": "Head",
        "l_shoulder": "LeftArm", "l_elbow": "LeftForeArm", "l_wrist": "LeftHand",
        "r_shoulder": "RightArm", "r_elbow": "RightForeArm", "r_wrist": "RightHand",
        "l_hip": "LeftUpLeg", "l_knee": "LeftLeg", "l_ankle": "LeftFoot", "l_toe": "LeftToeBase",
        "r_hip": "RightUpLeg", "r_knee": "RightLeg", "r_ankle": "RightFoot", "r_toe": "RightToeBase",
        "l_hand": "LeftHandMiddle1", "r_hand": "RightHandMiddle1",  # Mixamo's middle-finger base
    },
}


# Sources whose joints are named by index ("j0", "j1", ...): such names say nothing, so a
# skeleton matches one of these maps only when its joint tree is that source's own.
_BY_INDEX = ("cmu", "h36m")


def _source_parents(name: str) -> np.ndarray:
    from humotion.motion.cmu import load_cmu_skeleton
    from humotion.motion.h36m import H36M_PARENTS

    return load_cmu_skeleton()[0] if name == "cmu" else H36M_PARENTS


def _matches(name: str, skeleton: Skeleton) -> bool:
    """Whether JOINT_MAPS[name] may be tried on ``skeleton`` (by-index maps: same tree only)."""
    if name not in _BY_INDEX:
        return True
    parents = _source_parents(name)
    return len(skeleton.parents) == len(parents) and bool(np.array_equal(skeleton.parents, parents))


def detect_joint_map(skeleton: Skeleton) -> str:
    """Name of the JOINT_MAPS entry that covers most of ``skeleton``'s joints (a by-index map,
    CMU or H3.6M, only for a skeleton with that source's joint tree)."""
    names = set(skeleton.names)
    covered = {k: sum(v in names for v in m.values()) for k, m in JOINT_MAPS.items()}
    scores = {k: n for k, n in covered.items() if _matches(k, skeleton)}
    best = max(scores, key=scores.get)
    if scores[best] < 8:
        hint = ""
        if any(covered[k] >= 8 for k in _BY_INDEX):
            hint = " (joints named j0, j1, ... map as CMU or Human3.6M only with that source's joint tree)"
        raise InputError(
            "cannot map this skeleton onto the canonical joints; pass a joint map "
            f"(canonical name -> source joint) for joints such as {', '.join(skeleton.names[:6])}{hint}"
        )
    return best


def to_canonical(motion: Motion, joint_map: dict[str, str] | str | None = None) -> Motion:
    """Re-express ``motion`` on the canonical skeleton.

    Args:
        motion: any source Motion, positions (T, J_src, 3).
        joint_map: canonical name -> source joint name, or the name of an entry of
            JOINT_MAPS; detected from the joint names when None.
    Returns:
        Motion with positions (T, 21, 3); canonical joints the source lacks hold 0 and are
        False in the mask.
    """
    if motion.skeleton == CANONICAL:
        return motion
    if joint_map is None:
        joint_map = detect_joint_map(motion.skeleton)
    if isinstance(joint_map, str):
        joint_map = JOINT_MAPS[joint_map]
    for canon, src in joint_map.items():
        if canon not in CANONICAL_JOINTS:
            raise InputError(f"not a canonical joint; known: {', '.join(CANONICAL_JOINTS)}", field=canon)
    T = motion.num_frames
    positions = np.zeros((T, len(CANONICAL_JOINTS), 3), np.float32)
    mask = np.zeros((T, len(CANONICAL_JOINTS)), bool)
    names = set(motion.skeleton.names)
    for j, canon in enumerate(CANONICAL_JOINTS):
        src = joint_map.get(canon)
        if src is None or src not in names:
            continue
        s = motion.skeleton.index(src)
        positions[:, j] = motion.positions[:, s]
        mask[:, j] = motion.mask[:, s]
    positions[~mask] = 0.0
    return Motion(positions, motion.fps, CANONICAL, action=motion.action, mask=mask, source=motion.source, meta=dict(motion.meta))
