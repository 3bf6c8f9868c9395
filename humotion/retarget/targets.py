"""IK targets from a canonical human motion: per-limb scaling, ground alignment, orientations.

Scaling. The robot's zero pose (all hinges 0, base at the origin facing +x) gives, for every
mapped robot frame, where it sits. Each mapped human joint hangs off its nearest mapped
ancestor:

* limb roots (shoulders, hips, neck) are rigid on the trunk: target = ancestor target +
  R_trunk(t) @ (robot offset in the zero pose);
* the other joints follow the human bone: target = ancestor target + k * (human joint -
  human ancestor), k = robot segment / human segment (median over the clip) when the limb's
  scale is ``auto``, else the configured number;
* the root (pelvis) moves by the leg ratio (robot leg / human leg), so steps keep their length
  relative to the robot's legs; the feet do not swing with the hips as the pelvis turns
  (:func:`hip_swing`): a bow leaves them where the human's stand;
* the body above the ankles is carried ahead of the feet by as much as the robot's standing
  reference pose carries its pelvis ahead of its ankles (:func:`stance_offset`; 0 for a robot
  that stands with them aligned, as a human does) while the human stands
  (:func:`standing_weight`; eased out as it steps): its CoM stays over its own feet.

Ground alignment: all targets are shifted vertically so the robot's sole frames sit at z = 0 in
the frames where the human feet are in contact (median), no fixed offset.

Orientations from joint triplets (R is the rotation from the human's neutral stance, applied
to the robot frame's zero-pose orientation): pelvis from the hips and spine, trunk from the
hips and neck, torso from the shoulders and spine-to-neck, head from neck -> head with the
shoulder line, hands from elbow -> wrist, feet from ankle -> toe (heading and pitch, relative
to the pitch the foot has when planted; no roll).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from humotion.errors import InputError
from humotion.geometry import geom_points
from humotion.motion.canonical import CANONICAL, CANONICAL_INDEX, CANONICAL_JOINTS
from humotion.motion.rotations import matrix_from_quat, quat_from_matrix
from humotion.retarget.contacts import (
    detect_foot_contacts,
    floor_levels,
    reconstruct_root_travel,
)
from humotion.retarget.hands import hand_shapes, keep_hand_contact
from humotion.retarget.robots import Robot, frame_type_of

J = CANONICAL_INDEX
LIMB_OF = {
    "pelvis": "torso", "spine": "torso", "chest": "torso", "neck": "torso", "head": "head",
    "l_shoulder": "arms", "l_elbow": "arms", "l_wrist": "arms", "l_hand": "arms",
    "r_shoulder": "arms", "r_elbow": "arms", "r_wrist": "arms", "r_hand": "arms",
    "l_hip": "legs", "l_knee": "legs", "l_ankle": "legs", "l_toe": "legs",
    "r_hip": "legs", "r_knee": "legs", "r_ankle": "legs", "r_toe": "legs",
}
LIMB_ROOTS = ("l_shoulder", "r_shoulder", "l_hip", "r_hip", "neck")


@dataclass
class Frame:
    """A robot frame an IK task drives.

    Attributes:
        name, kind: MJCF name and "site" / "body" / "geom".
        joint: the canonical human joint it follows ("" for a foot's sole frame).
        position_weight, orientation_weight: task costs.
        pose: (T, 7) target poses, quaternion wxyz then position xyz (mink's wxyz_xyz), world frame.
    """

    name: str
    kind: str
    joint: str
    position_weight: float
    orientation_weight: float
    pose: np.ndarray


@dataclass
class Targets:
    """Everything the IK needs from the human side.

    Attributes:
        frames: the driven robot frames (feet last, left then right).
        contacts: (T, 2) bool human foot contact (left, right).
        scale_info: the ratios used (for the metrics JSON).
        human: (T, 21, 3) the human positions used (gaps filled, travel reconstructed).
    """

    frames: list[Frame]
    contacts: np.ndarray
    scale_info: dict
    human: np.ndarray

    @property
    def feet(self) -> list[Frame]:
        return [f for f in self.frames if f.joint == ""]


def nearest_mapped_ancestor(joint: str, mapped) -> str:
    """The closest canonical ancestor of ``joint`` that is in ``mapped`` (pelvis at the latest)."""
    k = CANONICAL.parents[J[joint]]
    while k >= 0 and CANONICAL_JOINTS[k] not in mapped:
        k = CANONICAL.parents[k]
    return CANONICAL_JOINTS[max(k, 0)]


def leg_length(lengths, zero, mapped) -> tuple[float, float]:
    """(robot, human) summed hip-knee-ankle lengths over both legs; ``lengths(a, b)`` gives the
    human segment length, ``zero`` the robot zero-pose frames, ``mapped`` joint -> TargetSpec."""
    robot_leg = human_leg = 0.0
    for side in ("l", "r"):
        chain = [f"{side}_hip", f"{side}_knee", f"{side}_ankle"]
        if all(c in mapped for c in chain):
            for a, b in zip(chain[:-1], chain[1:]):
                robot_leg += float(np.linalg.norm(zero[mapped[b].frame][0] - zero[mapped[a].frame][0]))
                human_leg += lengths(a, b)
    return robot_leg, human_leg


# -- robot zero pose ---------------------------------------------------------------------------

def zero_pose_frames(robot: Robot) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """World position (3,) and rotation (3, 3) of every configured frame with all hinges at 0
    and the base at the origin, identity orientation (computed once per robot; read-only)."""
    if "_zero_pose_frames" not in robot.__dict__:
        robot.__dict__["_zero_pose_frames"] = _zero_pose_frames(robot)
    return robot.__dict__["_zero_pose_frames"]


def _zero_pose_frames(robot: Robot) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    m = robot.model
    d = mujoco.MjData(m)
    # The standing reference (qpos0 unless the config gives a reference_pose: a model whose
    # zero pose does not stand would give its scaling, orientations and soles from a splay).
    q = robot.reference_qpos
    q[:3] = 0.0
    q[3:7] = (1, 0, 0, 0)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    out = {}
    cfg = robot.config
    names = [(t.frame, t.frame_type) for t in cfg.targets] + [(f.frame, f.frame_type) for f in cfg.feet]
    for name, kind in names:
        kind = frame_type_of(m, name, kind)
        pos, rot = frame_pose(m, d, name, kind)
        pos.setflags(write=False)
        rot.setflags(write=False)
        out[name] = (pos, rot)
    return out


def sole_corners(robot: Robot, foot) -> np.ndarray:
    """(4, 3) lower corners of the box around a foot's geoms' surfaces, in the sole frame (standing reference pose)."""
    cache = robot.__dict__.setdefault("_sole_corners", {})
    if foot.side not in cache:
        cache[foot.side] = _sole_corners(robot, foot)
    return cache[foot.side]


def _sole_corners(robot: Robot, foot) -> np.ndarray:
    from humotion.retarget.robots import collision_geoms

    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.reference_qpos  # the standing reference, as _zero_pose_frames
    mujoco.mj_kinematics(m, d)
    kind = frame_type_of(m, foot.frame, foot.frame_type)
    pos, rot = frame_pose(m, d, foot.frame, kind)
    pts = []
    for name in foot.geoms:
        for g in collision_geoms(m, name):
            # The geom's own surface (a capsule or sphere by its radius), not its turned bounding
            # box: a pitched heel capsule's box reaches 10 mm below it, and held the sole up.
            local, r = geom_points(m, g)
            world = d.geom_xpos[g] + local @ d.geom_xmat[g].reshape(3, 3).T
            for axis in rot.T:
                pts += [world + r * axis, world - r * axis]
    pts = (np.concatenate(pts) - pos) @ rot
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    return np.array([[x, y, lo[2]] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])


def frame_pose(m, d, name: str, kind: str) -> tuple[np.ndarray, np.ndarray]:
    if kind == "site":
        o = d.site(name)
        return o.xpos.copy(), o.xmat.reshape(3, 3).copy()
    if kind == "body":
        o = d.body(name)
        return o.xpos.copy(), o.xmat.reshape(3, 3).copy()
    o = d.geom(name)
    return o.xpos.copy(), o.xmat.reshape(3, 3).copy()


# -- human side --------------------------------------------------------------------------------

def fill_gaps(positions: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation in time of joints missing in some frames.

    Args:
        positions: (T, 21, 3); mask: (T, 21) bool.
    Returns:
        positions (T, 21, 3) float64 with gaps filled, present (21,) bool: joints given in at
        least one frame.
    """
    p = positions.astype(np.float64).copy()
    present = mask.any(axis=0)
    t = np.arange(len(p))
    for j in np.where(present & ~mask.all(axis=0))[0]:
        ok = mask[:, j]
        for k in range(3):
            p[:, j, k] = np.interp(t, t[ok], p[ok, j, k])
    return p, present


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-9)


def frame_from_axes(y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(T, 3, 3) right-handed rotations with the given lateral (y) and up (z) hints; z wins."""
    z = _unit(z)
    x = _unit(np.cross(y, z))
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


FOOT_JOINTS = ("l_ankle", "l_toe", "r_ankle", "r_toe")  # stay where the human's feet are (the stance offset)


def _forward(lateral: np.ndarray) -> np.ndarray:
    """(T, 3) horizontal unit forward of a body whose left-pointing axis is ``lateral`` (T, 3)."""
    f = np.cross(lateral, [0.0, 0.0, 1.0])
    f[:, 2] = 0.0
    return _unit(f)


STILL_SPEED, STEP_SPEED = 0.1, 0.4  # m/s of the pelvis: standing below the first, stepping above the second
STANCE_EASE_S = 0.5
STANCE_MIN_M = 0.002  # less is where the config put the frames, not a stance: the bundled robots' 0.0-0.3 mm


def standing_weight(pelvis: np.ndarray, fps: float) -> np.ndarray:
    """(T,) 1 where the human stands (pelvis ``pelvis`` (T, 3) slower than STILL_SPEED over the
    ground), 0 where it steps (faster than STEP_SPEED), eased between over STANCE_EASE_S: the
    stance offset is a standing robot's; a walking one keeps the human's pelvis over its feet
    (carried ahead, the trailing leg of the H1's walk reached past full stretch and tilted its
    pelvis 10 deg)."""
    T = len(pelvis)
    if T < 2:
        return np.ones(T)
    speed = np.linalg.norm(np.gradient(pelvis[:, :2], axis=0), axis=1) * fps
    w = np.clip((STEP_SPEED - speed) / (STEP_SPEED - STILL_SPEED), 0.0, 1.0)
    n = max(1, int(round(STANCE_EASE_S * fps)))
    kernel = np.ones(n) / n
    return np.convolve(np.pad(w, (n // 2, n - 1 - n // 2), mode="edge"), kernel, mode="valid")


def stance_offset(robot: Robot, zero: dict | None = None) -> float:
    """How far (m) the robot's standing reference pose carries its pelvis ahead of its ankles
    (0 without feet): the retarget carries the body that much further ahead of the feet than the
    human's. A human stands with the pelvis over the ankles and the CoM over the middle of the
    foot; a robot whose foot reaches far ahead of its ankle (dm_control's CMU humanoid, the H1,
    the GR1T2: 36-53 mm in their proposed stands) stood that way with its CoM at or behind the
    heel, and the playback IK bent its neck 29 cm to bring the CoM over the feet.
    ``zero``: :func:`zero_pose_frames` when already computed."""
    cfg = robot.config
    pelvis = cfg.target("pelvis")
    ankles = [cfg.target(f.ankle) for f in cfg.feet]
    if pelvis is None or not ankles or any(a is None for a in ankles):
        return 0.0
    zero = zero_pose_frames(robot) if zero is None else zero
    ahead = float(zero[pelvis.frame][0][0] - np.mean([zero[a.frame][0][0] for a in ankles]))
    return ahead if abs(ahead) >= STANCE_MIN_M else 0.0


SWING_TAKEN_BACK = {**{j: 1.0 for j in FOOT_JOINTS}, "l_knee": 0.5, "r_knee": 0.5}  # share of the hips' swing (hip_swing)


def hip_swing(present, mapped, zero, rule) -> np.ndarray | None:
    """(T, 3) how far the hip targets swing as the pelvis turns about its frame: the robot's
    zero-pose offset from its pelvis frame to its hips' midpoint, turned by the pelvis rule minus
    itself; None where the hips are not both mapped.

    A robot whose pelvis frame sits high above its hip joints (the H1's 17 cm, the G1's 10 cm)
    swung its hip targets, and the knee, ankle and sole targets hanging from them, back by that
    lever times the tilt in a bow: the soles' targets went 11 cm behind the human's unmoving feet
    on the H1 (6 cm on the G1), and the tracking, its feet pinned where they stood, leant its
    legs 0.16 rad to follow. The feet are taken back by the swing (:data:`SWING_TAKEN_BACK`:
    ankles and toes whole, the knees half). The hips keep it: a bow with the hips back, as a person bows, balances;
    the upper body turned about the hips instead (tried) put the CoM ahead of the feet."""
    if not all(h in mapped and present[J[h]] for h in ("pelvis", "l_hip", "r_hip")):
        return None
    off = 0.5 * (zero[mapped["l_hip"].frame][0] + zero[mapped["r_hip"].frame][0]) - zero[mapped["pelvis"].frame][0]
    return rule(mapped["pelvis"].orientation or "trunk") @ off - off


def _first_present(p, present, names):
    for n in names:
        if present[J[n]]:
            return p[:, J[n]]
    return None


def _lateral(p, present, pairs):
    for a, b in pairs:
        if present[J[a]] and present[J[b]]:
            return p[:, J[a]] - p[:, J[b]]
    return np.tile([0.0, 1.0, 0.0], (len(p), 1))


HIPS = (("l_hip", "r_hip"), ("l_shoulder", "r_shoulder"))  # lateral pairs, the first present used
SHOULDERS = (("l_shoulder", "r_shoulder"), ("l_hip", "r_hip"))


def orientation_rule(kind: str, p: np.ndarray, present: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotation of a body part from the neutral stance (identity when standing facing +x)."""
    pelvis = p[:, J["pelvis"]]
    if kind in ("pelvis", "trunk"):
        top = ("spine", "chest", "neck") if kind == "pelvis" else ("neck", "chest", "spine")
        up = _first_present(p, present, top)
        up = np.tile([0.0, 0, 1], (len(p), 1)) if up is None else up - pelvis
        return frame_from_axes(_lateral(p, present, HIPS), up)
    if kind == "torso":
        base = _first_present(p, present, ("spine", "pelvis"))
        top = _first_present(p, present, ("neck", "chest", "head"))
        up = np.tile([0.0, 0, 1], (len(p), 1)) if top is None else top - base
        return frame_from_axes(_lateral(p, present, SHOULDERS), up)
    if kind == "head":
        if present[J["head"]] and present[J["neck"]]:
            up = p[:, J["head"]] - p[:, J["neck"]]
        else:
            return orientation_rule("torso", p, present)
        return frame_from_axes(_lateral(p, present, SHOULDERS), up)
    raise InputError(f"orientation rule `{kind}` needs a side; use hand_rotation / foot_rotation", field=kind)


def align_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T, 3, 3) minimal rotations taking unit vector a (3,) onto each row of b (T, 3)."""
    a = a / np.linalg.norm(a)
    b = _unit(b)
    v = np.cross(a, b)
    c = b @ a
    s = np.linalg.norm(v, axis=-1)
    axis = v / np.maximum(s, 1e-12)[:, None]
    angle = np.arctan2(s, c)
    return Rotation.from_rotvec(axis * angle[:, None]).as_matrix()


def foot_rotation(ankle: np.ndarray, toe: np.ndarray | None, trunk: np.ndarray, contact: np.ndarray):
    """(T, 3, 3) foot rotation from the neutral stance.

    The foot's forward axis is ankle -> toe, its lateral axis is the trunk's (no roll of its
    own), and the pitch the foot has when planted (median over contact frames; the toe joint
    sits below the ankle) is removed, so a planted foot is level. ``trunk``: (T, 3, 3) trunk
    rotations (used alone when there is no toe)."""
    if toe is None:
        return trunk.copy()
    x = _unit(toe - ankle)
    lateral = trunk[:, :, 1]
    z = _unit(np.cross(x, lateral))
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=-1)
    pitch = np.arcsin(np.clip(-x[:, 2], -1.0, 1.0))
    ref = float(np.median(pitch[contact])) if contact.any() else float(np.median(pitch))
    return R @ Rotation.from_euler("y", -ref).as_matrix()


ARMS = (("l_shoulder", "l_elbow", "l_wrist"), ("r_shoulder", "r_elbow", "r_wrist"))


def reach_from_shoulder(pos: dict, p: np.ndarray, arm: tuple, robot_segments: list, scale_info: dict,
                        key_joints: np.ndarray) -> None:
    """At the frames where a key gives ``arm``'s wrist but not its elbow, place the wrist
    target (and the elbow on the way to it) from the shoulder, scaled by the whole arm's length.

    Such a key says where the hand goes; the elbow between (interpolated, or synthesized) may
    still hang by the side, and the chain shoulder -> elbow -> wrist scaled segment by segment
    (a robot's forearm and upper arm scale differently) then puts a raised hand 12 cm above the
    shoulder of a G1 instead of at arm's length: the arm bends 60 deg off the key's direction.

    Args:
        pos: joint -> (T, 3) targets, changed in place. p: (T, 21, 3) human positions.
        arm: (shoulder, elbow, wrist) canonical names. robot_segments: the robot's upper arm and
            forearm lengths (m). scale_info: per-joint segment scales (robot / human).
        key_joints: (T, 21) the joints each key gives.
    """
    s, e, w = arm
    frames = key_joints[:, J[w]] & ~key_joints[:, J[e]]
    if not frames.any():
        return
    upper, fore = robot_segments
    human = upper / max(scale_info[e], 1e-9) + fore / max(scale_info[w], 1e-9)
    k = (upper + fore) / max(human, 1e-9)
    reach = k * (p[frames, J[w]] - p[frames, J[s]])
    pos[w][frames] = pos[s][frames] + reach
    pos[e][frames] = pos[s][frames] + upper / (upper + fore) * reach


def _median_length(p, a, b, mask=None):
    """Median length (m) of the human segment a-b over the frames of ``p`` (T, 21, 3) that
    measure it best: where the whole body is given, else where both ends are, else all. A
    gap-filled (interpolated) segment shortens between its keys, and a hand-written key may
    place an elbow anywhere along the arm; a full-body key (a ``pose:``) or a real frame has the
    performer's bones."""
    rows = slice(None)
    if mask is not None:
        m = np.asarray(mask, bool)
        for pick in (m.all(axis=1), m[:, J[a]] & m[:, J[b]]):
            if pick.any():
                rows = pick
                break
    return float(np.median(np.linalg.norm(p[rows, J[a]] - p[rows, J[b]], axis=1)))


def _pose_array(pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    return np.concatenate([quat_from_matrix(rot), pos], axis=1)


def build_targets(positions: np.ndarray, mask: np.ndarray, fps: float, robot: Robot,
                  hand_contact: bool = False, given: np.ndarray | None = None,
                  key_joints: np.ndarray | None = None) -> Targets:
    """Scaled, ground-aligned IK targets for ``robot``.

    Args:
        positions: (T, 21, 3) canonical joint locations (metres, z-up); mask (T, 21) bool.
        fps: frames per second.
        robot: the robot.
        hand_contact: hands that come together in the human come together on the robot
            (:func:`humotion.retarget.hands.keep_hand_contact`): for keys that ask for it, like a clap. Off for mocap,
            whose clasped hands would press into each other on a robot with thicker limbs.
        given: (T, 21) bool, the entries a person gave (the keys of a synthesized motion): the
            segment lengths the limbs are scaled by come from those (default: ``mask``).
        key_joints: (T, 21) bool, the joints each key gives: where a key gives a wrist without
            its elbow, the hand's target is scaled straight from the shoulder
            (:func:`reach_from_shoulder`).
    Returns:
        Targets (poses (T, 7) per driven frame, human contacts (T, 2)).
    """
    cfg = robot.config
    p, present = fill_gaps(positions, mask)
    if not present[J["pelvis"]]:
        raise InputError("the motion has no pelvis (the root): cannot retarget", field="pelvis")
    foot_joints = [J[n] for f in cfg.feet for n in (f.ankle, f.toe) if present[J[n]]]
    p = reconstruct_root_travel(p, foot_joints, fps)
    T = len(p)

    contacts = np.zeros((T, 2), bool)
    feet_present = [f for f in cfg.feet if present[J[f.ankle]]]
    if feet_present:
        with_toes = all(present[J[f.toe]] for f in feet_present)
        levels = floor_levels([p[:, J[f.ankle]] for f in feet_present],
                              [p[:, J[f.toe]] for f in feet_present] if with_toes else [])
        for i, f in enumerate(cfg.feet):
            if f in feet_present:
                toe = p[:, J[f.toe]] if with_toes else None
                contacts[:, i] = detect_foot_contacts(p[:, J[f.ankle]], toe, fps, cfg.contact_height,
                                                      cfg.contact_speed, floor=levels)

    zero = zero_pose_frames(robot)
    mapped = {t.joint: t for t in cfg.targets if present[J[t.joint]]}

    def mapped_ancestor(j: str) -> str:
        return nearest_mapped_ancestor(j, mapped)

    rules: dict[str, np.ndarray] = {}

    def rule(kind: str) -> np.ndarray:
        if kind not in rules:
            rules[kind] = orientation_rule(kind, p, present)
        return rules[kind]

    # Root: moves by the leg ratio.
    scale_info = {}
    measured = mask if given is None else given
    robot_leg, human_leg = leg_length(lambda a, b: _median_length(p, a, b, measured), zero, mapped)
    legs_scale = cfg.scale.get("legs", "auto")
    if legs_scale != "auto":
        root_scale = float(legs_scale)
    elif human_leg > 0:
        root_scale = robot_leg / human_leg
    else:
        root_scale = zero[mapped["pelvis"].frame][0][2] / max(np.median(p[:, J["pelvis"], 2]), 1e-3)
    scale_info["root"] = root_scale

    pos: dict[str, np.ndarray] = {"pelvis": p[:, J["pelvis"]] * root_scale}
    for j in CANONICAL_JOINTS[1:]:
        if j not in mapped:
            continue
        a = mapped_ancestor(j)
        fa, fj = mapped[a].frame, mapped[j].frame
        offset0 = zero[fj][0] - zero[fa][0]
        if j in LIMB_ROOTS:
            kind = mapped[a].orientation or ("trunk" if a == "pelvis" else "torso")
            pos[j] = pos[a] + rule(kind) @ offset0
            continue
        limb_scale = cfg.scale.get(LIMB_OF[j], "auto")
        if limb_scale == "auto":
            human = _median_length(p, j, a, measured)
            k = np.linalg.norm(offset0) / human if human > 1e-6 else 0.0
        else:
            k = float(limb_scale)
        if LIMB_OF[j] == "legs":
            # Legs a little shorter than the robot's: at a human's straight-legged stand the robot
            # keeps its knees bent, away from full extension, where a millimetre of pelvis height
            # takes a large knee motion.
            k *= cfg.leg_reach
        scale_info[j] = float(k)
        bone = p[:, J[j]] - p[:, J[a]]
        if LIMB_OF[j] == "torso" and np.linalg.norm(offset0) > 1e-6:
            # A robot's trunk is rigid: the offset to this frame keeps the robot's own slant, turned
            # as the human's bone turns from upright (and the way the shoulders face). The scaled
            # human bone stood Booster T1's chest straight over its waist, 62 mm ahead of where its
            # trunk sits, and the arms hung from there pulled its soles 6 cm off their targets.
            turn = frame_from_axes(_lateral(p, present, SHOULDERS), bone)
            stretch = k * np.linalg.norm(bone, axis=-1) / np.linalg.norm(offset0)
            pos[j] = pos[a] + stretch[:, None] * (turn @ offset0)
        else:
            pos[j] = pos[a] + k * bone
    swing = hip_swing(present, mapped, zero, rule)
    if swing is not None:
        for j, share in SWING_TAKEN_BACK.items():
            if j in pos:
                pos[j] = pos[j] - share * swing
    stance = stance_offset(robot, zero)
    if stance:
        ahead = (stance * standing_weight(p[:, J["pelvis"]], fps))[:, None] * _forward(_lateral(p, present, HIPS))
        for j in pos:
            if j not in FOOT_JOINTS:
                pos[j] = pos[j] + ahead
    scale_info["stance_offset_m"] = stance

    if key_joints is not None:
        for arm in ARMS:
            if all(j in mapped for j in arm):
                reach_from_shoulder(pos, p, arm, [np.linalg.norm(zero[mapped[b].frame][0] - zero[mapped[a].frame][0])
                                                  for a, b in zip(arm, arm[1:])], scale_info, key_joints)
    forearms = {j: p[:, J[j]] - p[:, J[mapped_ancestor(j)]] for j in ("l_wrist", "r_wrist") if j in mapped}
    if hand_contact:
        keep_hand_contact(pos, forearms, p, 0.5 * (scale_info.get("l_wrist", 1.0) + scale_info.get("r_wrist", 1.0)),
                          hand_shapes(robot), cfg.collision_margin)
    trunk = rule("trunk")
    frames: list[Frame] = []
    for j, t in mapped.items():
        if t.position_weight == 0 and t.orientation_weight == 0:
            continue
        kind = frame_type_of(robot.model, t.frame, t.frame_type)
        r0 = zero[t.frame][1]
        if t.orientation == "hand":
            elbow = mapped_ancestor(j)
            forearm0 = zero[t.frame][0] - zero[mapped[elbow].frame][0]
            rot = align_rotation(forearm0, forearms.get(j, p[:, J[j]] - p[:, J[elbow]])) @ r0
        elif t.orientation is not None:
            rot = rule(t.orientation) @ r0
        else:
            rot = np.tile(r0, (T, 1, 1))
        frames.append(Frame(t.frame, kind, j, t.position_weight, t.orientation_weight if t.orientation else 0.0,
                            _pose_array(pos[j], rot)))

    for i, f in enumerate(cfg.feet):
        kind = frame_type_of(robot.model, f.frame, f.frame_type)
        weight = f.position_weight if f.ankle in pos else 0.0
        ankle = pos.get(f.ankle, pos["pelvis"])
        toe = p[:, J[f.toe]] if present[J[f.toe]] else None
        r_foot = foot_rotation(p[:, J[f.ankle]], toe, trunk, contacts[:, i])
        ankle_frame = cfg.target(f.ankle).frame
        sole = ankle + r_foot @ (zero[f.frame][0] - zero[ankle_frame][0])
        frames.append(Frame(f.frame, kind, "", weight, f.orientation_weight if weight else 0.0,
                            _pose_array(sole, r_foot @ zero[f.frame][1])))

    # Ground alignment: soles on z = 0 where the human feet are planted.
    soles = np.stack([fr.pose[:, 6] for fr in frames[-2:]], axis=1)  # (T, 2)
    if contacts.any():
        shift = -float(np.median(soles[contacts]))
    else:
        shift = -float(soles.min())
    for fr in frames:
        fr.pose[:, 6] += shift
    scale_info["ground_shift"] = shift
    # No sole target below the floor: lift a tilted sole until its lowest corner is at z = 0.
    for f, fr in zip(cfg.feet, frames[-2:]):
        corners = sole_corners(robot, f)  # (4, 3) in the sole frame
        rot = matrix_from_quat(fr.pose[:, :4])
        lowest = (rot[:, 2, :] @ corners.T).min(axis=1)  # (T,) lowest corner relative to the frame
        fr.pose[:, 6] = np.maximum(fr.pose[:, 6], -lowest)
    return Targets(frames=frames, contacts=contacts, scale_info=scale_info, human=p)
