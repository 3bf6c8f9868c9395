"""Fidelity: does a robot plan do what its keys ask?

The physics check says whether a plan is safe; this says whether it is the gesture. For every
key and every limb it constrains:

* the limb's direction (shoulder -> wrist, hip -> ankle, pelvis -> head) on the robot against
  the key's, in degrees (scale-free: a robot's arm is shorter than a human's);
* each constrained joint's position on the robot against its target after the retarget
  scaling, in metres (judged for the hands, reported for the rest);

between the keys, the tracking of the synthesized human (limb directions and hand positions,
frame by frame); the last frame against the last key's IK solution (every joint, radians); and
the time stretch (robot duration / asked duration).

A key the robot cannot meet (out of reach or limits: its best IK solution, found from several
seeds by :mod:`humotion.retarget.keyposes`, misses by more than the ``reachable_*`` settings) is
judged against that nearest reachable pose instead, and says so; one whose nearest reachable pose
is farther than ``reachable_max_*`` from it is missed (that pose is not the key any more). A plan is **faithful** when
every key is met within the settings' thresholds, the tracking, the final pose and the stretch
too; :func:`verdict` combines that with the physics check into passed / unsafe / unfaithful.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from humotion.motion.canonical import CANONICAL_INDEX, CANONICAL_JOINTS
from humotion.sim.settings import FidelitySettings, default_settings

J = CANONICAL_INDEX
# limb -> (root joint, end joint, the joints whose constraint makes a key constrain the limb)
LIMBS = {
    "left arm": ("l_shoulder", "l_wrist", ("l_elbow", "l_wrist", "l_hand")),
    "right arm": ("r_shoulder", "r_wrist", ("r_elbow", "r_wrist", "r_hand")),
    "left leg": ("l_hip", "l_ankle", ("l_knee", "l_ankle", "l_toe")),
    "right leg": ("r_hip", "r_ankle", ("r_knee", "r_ankle", "r_toe")),
    "trunk": ("pelvis", "head", ("neck", "head", "chest", "spine")),
}
HANDS = ("l_wrist", "r_wrist")

PASSED, UNSAFE, UNFAITHFUL = "passed", "unsafe", "unfaithful"


@dataclass
class KeyCheck:
    """One key's fidelity figures.

    Attributes:
        index, time_s: the key's number (0-based) and its time in the asked timing.
        robot_time_s: where it landed in the plan (after any retiming).
        direction_deg: limb -> robot direction error against the key (or the reachable pose).
        position_m: constrained joint -> robot position error against its scaled target.
        reachable: limb / hand -> False where the best IK solution of the key misses it.
        nearest_gap: limb / hand -> how far that best solution is from the key (deg or m).
        failures: why this key is missed, one line each.
    """

    index: int
    time_s: float
    robot_time_s: float
    direction_deg: dict
    position_m: dict
    reachable: dict
    nearest_gap: dict
    failures: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"index": self.index, "time_s": round(self.time_s, 4), "robot_time_s": round(self.robot_time_s, 4),
                "direction_deg": _round(self.direction_deg, 2), "position_m": _round(self.position_m, 4),
                "reachable": self.reachable, "nearest_gap": _round(self.nearest_gap, 4), "failures": self.failures}


@dataclass
class Fidelity:
    """How faithfully a plan follows its keys.

    Attributes:
        faithful: True when every figure below meets its threshold (None: nothing to judge,
            see ``reason``).
        reasons: why not, one line each, naming the key, the joint or limb and by how much.
        notes: the keys out of the robot's reach or limits, with how far their nearest reachable
            pose (the one judged instead) is from the key, e.g. "key 2 (1.52 s) r_wrist 30 mm".
        keys: per-key figures.
        worst_direction_deg, worst_hand_error_m: the largest key errors (None without such keys).
        tracking: between keys, limb direction error mean / max (deg) and hand error mean / max (m).
        final_joint_error_rad, final_joint: the last frame against the last key's IK solution.
        stretch: robot duration / asked duration.
        thresholds: the settings used.
        reason: why nothing was judged, when ``faithful`` is None.
    """

    faithful: bool | None
    reasons: list[str]
    notes: list[str]
    keys: list[KeyCheck]
    worst_direction_deg: float | None
    worst_hand_error_m: float | None
    tracking: dict
    final_joint_error_rad: float | None
    final_joint: str | None
    stretch: float
    thresholds: dict
    reason: str | None = None

    def to_dict(self) -> dict:
        return {"faithful": self.faithful, "reasons": self.reasons, "notes": self.notes,
                "worst_direction_deg": _r(self.worst_direction_deg, 2), "worst_hand_error_m": _r(self.worst_hand_error_m, 4),
                "tracking": _round(self.tracking, 4), "final_joint_error_rad": _r(self.final_joint_error_rad, 4),
                "final_joint": self.final_joint, "stretch": round(float(self.stretch), 4),
                "thresholds": self.thresholds, "reason": self.reason, "keys": [k.to_dict() for k in self.keys]}


def verdict(safe: bool, fidelity: dict | Fidelity | None) -> str:
    """``passed`` (safe and faithful), ``unsafe`` (the physics check failed) or ``unfaithful``
    (safe, but a key, the tracking, the final pose or the stretch is off). A plan without keys to
    judge (``faithful`` None) is judged on safety alone."""
    if not safe:
        return UNSAFE
    faithful = fidelity.faithful if isinstance(fidelity, Fidelity) else (fidelity or {}).get("faithful")
    return UNFAITHFUL if faithful is False else PASSED


class _Frames:
    """Robot frames for the canonical joints a robot config maps, by forward kinematics."""

    def __init__(self, robot):
        from humotion.retarget.robots import frame_type_of
        from humotion.retarget.targets import frame_pose

        self.model = robot.model
        self.data = mujoco.MjData(self.model)
        self._pose = frame_pose
        self.frames = {t.joint: (t.frame, frame_type_of(self.model, t.frame, t.frame_type))
                       for t in robot.config.targets}

    def positions(self, q: np.ndarray) -> dict[str, np.ndarray]:
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        return {j: self._pose(self.model, self.data, name, kind)[0] for j, (name, kind) in self.frames.items()}


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return float("nan")
    return float(np.degrees(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0))))


def limb_directions(points: dict[str, np.ndarray], human: np.ndarray, limbs) -> dict[str, float]:
    """limb -> angle (deg) between the robot's root -> end vector (``points``, joint -> (3,)) and
    the human's (``human`` (21, 3)), for the limbs whose two joints the robot maps."""
    out = {}
    for limb in limbs:
        a, b, _ = LIMBS[limb]
        if a in points and b in points:
            out[limb] = _angle_deg(points[b] - points[a], human[J[b]] - human[J[a]])
    return out


def robot_frame_for_time(robot_motion, t_s: float) -> int:
    """The plan frame that plays the asked time ``t_s`` (through ``meta['source_time_s']`` when
    the plan was retimed)."""
    return int(np.argmin(np.abs(asked_times(robot_motion) - t_s)))


def asked_times(robot_motion) -> np.ndarray:
    """(T',) the asked time (s) each plan frame plays: ``meta['source_time_s']`` when the plan
    was retimed, else frame / fps."""
    src = robot_motion.meta.get("source_time_s") if robot_motion.meta else None
    if src is not None and len(src) == robot_motion.num_frames:
        return np.asarray(src, float)
    return np.arange(robot_motion.num_frames) / robot_motion.fps


def measure_fidelity(robot, robot_motion, human, key_mask: np.ndarray, key_qpos: np.ndarray | None = None,
                     asked_duration_s: float | None = None, settings: FidelitySettings | None = None,
                     targets=None, judge_final: bool = True) -> Fidelity:
    """Fidelity of ``robot_motion`` to the keys of ``human``.

    Args:
        robot: the Robot (retarget config: which robot frame follows which human joint).
        robot_motion: the plan's RobotMotion (qpos (T', nq); ``meta['source_time_s']`` when retimed).
        human: the synthesized human Motion (positions (T, 21, 3), canonical), which passes
            through the keys exactly.
        key_mask: (T, 21) bool, True where a key constrains a joint.
        key_qpos: (K, nq) the key poses' best IK solutions (None: solved here).
        asked_duration_s: the duration the keys ask for (default: the human motion's).
        settings: thresholds (default: the bundled ``fidelity:`` settings).
        targets: the retarget targets of ``human`` (default: built here, as the planner does:
            with hands kept together where the keys bring them together, unless a recording).
        judge_final: judge the last frame against the last key's pose (off for a recording,
            whose evenly spaced stand-in keys are not poses a user asked to end in).
    Returns:
        Fidelity.
    """
    from humotion.retarget.keyposes import key_frames_of
    from humotion.retarget.targets import build_targets

    s = settings or default_settings().fidelity
    thresholds = {k: getattr(s, k) for k in s.__dataclass_fields__}
    asked = float(asked_duration_s if asked_duration_s is not None else human.num_frames / human.fps)
    stretch = robot_motion.duration / asked if asked > 0 else 1.0
    frames = key_frames_of(key_mask) if key_mask is not None else np.zeros(0, int)
    if len(frames) == 0:
        return Fidelity(None, [], [], [], None, None, {}, None, None, stretch, thresholds,
                        reason="no keys to judge (a recorded motion or a plan without key mask)")
    if targets is None:
        targets = build_targets(human.positions, human.mask, human.fps, robot, hand_contact=judge_final)
    if key_qpos is None:
        key_qpos = _solve_keys(robot, targets, frames)
    fk = _Frames(robot)
    pos = human.positions.astype(np.float64)
    target_pos = {fr.joint: fr.pose[:, 4:] for fr in targets.frames if fr.joint}
    reasons, notes, checks = [], [], []
    for k, t in enumerate(frames):
        t_s = t / human.fps
        rf = robot_frame_for_time(robot_motion, t_s)
        robot_pts = fk.positions(robot_motion.qpos[rf])
        best_pts = fk.positions(key_qpos[k])
        given = [CANONICAL_JOINTS[j] for j in np.flatnonzero(key_mask[t])]
        limbs = [name for name, (_, _, by) in LIMBS.items() if any(g in by for g in given)]
        key_dirs = limb_directions(best_pts, pos[t], limbs)
        c = KeyCheck(k, t_s, rf / robot_motion.fps, {}, {}, {}, {})
        for limb in limbs:
            a, b, _ = LIMBS[limb]
            if a not in robot_pts or b not in robot_pts:
                notes.append(f"key {k} ({t_s:.2f} s) {limb}: not judged (the robot config maps no {a} or {b})")
                continue
            gap = key_dirs[limb]
            c.nearest_gap[limb] = gap
            c.reachable[limb] = bool(gap <= s.reachable_direction_deg)
            if c.reachable[limb]:
                err = limb_directions(robot_pts, pos[t], [limb])[limb]
            else:
                err = _angle_deg(robot_pts[b] - robot_pts[a], best_pts[b] - best_pts[a])
                notes.append(f"key {k} ({t_s:.2f} s) {limb} {gap:.0f} deg")
                if gap > s.reachable_max_direction_deg:
                    c.failures.append(_beyond(k, t_s, limb, f"{gap:.0f} deg", f"{s.reachable_max_direction_deg:g} deg"))
            c.direction_deg[limb] = err
            if err > s.limb_direction_deg:
                c.failures.append(f"key {k} ({t_s:.2f} s) {limb}: direction {err:.0f} deg off "
                                  f"(limit {s.limb_direction_deg:g})")
        for j in given:
            if j not in target_pos or j not in robot_pts:
                continue
            target = target_pos[j][t]
            err = float(np.linalg.norm(robot_pts[j] - target))
            if j in HANDS:
                gap = float(np.linalg.norm(best_pts[j] - target))
                c.nearest_gap[j] = gap
                c.reachable[j] = bool(gap <= s.reachable_error_m)
                if not c.reachable[j]:
                    err = float(np.linalg.norm(robot_pts[j] - best_pts[j]))
                    notes.append(f"key {k} ({t_s:.2f} s) {j} {gap * 1000:.0f} mm")
                    if gap > s.reachable_max_error_m:
                        c.failures.append(_beyond(k, t_s, j, f"{gap * 1000:.0f} mm",
                                                  f"{s.reachable_max_error_m * 1000:g} mm"))
                if err > s.hand_error_m:
                    c.failures.append(f"key {k} ({t_s:.2f} s) {j}: {err * 1000:.0f} mm from its target "
                                      f"(limit {s.hand_error_m * 1000:g} mm)")
            c.position_m[j] = err
        reasons += c.failures
        checks.append(c)

    tracking = _tracking(robot_motion, human, fk, target_pos)
    if tracking["direction_deg_mean"] is not None and tracking["direction_deg_mean"] > s.tracking_direction_deg_mean:
        reasons.append(f"between keys: limb directions {tracking['direction_deg_mean']:.0f} deg off the synthesized "
                       f"human on average (limit {s.tracking_direction_deg_mean:g})")
    hinges = _hinge_qadr(robot.model)
    diff = np.abs(robot_motion.qpos[-1, hinges] - key_qpos[-1, hinges])
    final_err = float(diff.max()) if len(diff) else 0.0
    names = _hinge_names(robot.model)
    final_joint = names[int(np.argmax(diff))] if len(diff) else None
    if not judge_final:
        final_err, final_joint = None, None
    elif final_err > s.final_joint_rad:
        reasons.append(f"the last frame is {final_err:.2f} rad from the last key's pose at {final_joint} "
                       f"(limit {s.final_joint_rad:g})")
    if stretch > s.max_stretch + 1e-9:
        reasons.append(f"the plan takes {stretch:.2f}x the asked duration ({robot_motion.duration:.2f} s for "
                       f"{asked:.2f} s; limit {s.max_stretch:g}x)")
    dirs = [v for c in checks for v in c.direction_deg.values()]
    hands = [v for c in checks for j, v in c.position_m.items() if j in HANDS]
    return Fidelity(not reasons, reasons, notes, checks, max(dirs) if dirs else None, max(hands) if hands else None,
                    tracking, final_err, final_joint, stretch, thresholds)


def _beyond(k: int, t_s: float, what: str, gap: str, limit: str) -> str:
    """The failure of a key whose nearest reachable pose is too far from it to stand for it."""
    return (f"key {k} ({t_s:.2f} s) {what}: the nearest pose the robot reaches is {gap} from the key's "
            f"(more than {limit}: the robot cannot make this key)")


def plan_keys(path):
    """(human Motion, key_mask (T, 21), key_qpos (K, nq) or None, asked duration s, recorded) stored
    in a ``plan.npz``, read without the pipeline stage (``recorded``: the plan of a recording, whose
    keys are evenly spaced stand-ins); None for a file without keys (a robot motion)."""
    import json

    from humotion.motion.canonical import CANONICAL
    from humotion.motion.motion import Motion

    with np.load(path, allow_pickle=False) as z:
        if "key_mask" not in z or "human_positions" not in z or not z["key_mask"].any():
            return None
        meta = json.loads(str(z["meta_json"])) if "meta_json" in z else {}
        human = Motion(z["human_positions"], float(z["human_fps"]), CANONICAL, mask=z["human_mask"], source=str(path))
        keys = (meta.get("key_poses") or {}).get("qpos")
        return (human, z["key_mask"], None if keys is None else np.asarray(keys, float), meta.get("asked_duration_s"),
                meta.get("synthesizer") == "recorded motion")


def _tracking(robot_motion, human, fk: _Frames, target_pos: dict) -> dict:
    """Limb direction and hand errors of every plan frame against the human at its asked time."""
    pos = human.positions.astype(np.float64)
    dirs, hands = [], []
    human_frames = np.clip(np.round(asked_times(robot_motion) * human.fps).astype(int), 0, human.num_frames - 1)
    for f, t in enumerate(human_frames):
        pts = fk.positions(robot_motion.qpos[f])
        d = limb_directions(pts, pos[t], LIMBS)
        dirs += [v for v in d.values() if np.isfinite(v)]
        hands += [float(np.linalg.norm(pts[j] - target_pos[j][t])) for j in HANDS if j in pts and j in target_pos]
    return {"direction_deg_mean": float(np.mean(dirs)) if dirs else None,
            "direction_deg_max": float(np.max(dirs)) if dirs else None,
            "hand_error_m_mean": float(np.mean(hands)) if hands else None,
            "hand_error_m_max": float(np.max(hands)) if hands else None}


def _solve_keys(robot, targets, frames) -> np.ndarray:
    from humotion.retarget.ik import IkSolver
    from humotion.retarget.keyposes import KeyPoseSolver

    return KeyPoseSolver(IkSolver(robot)).solve(targets, frames, human=targets.human).qpos


def _hinge_qadr(model) -> np.ndarray:
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    return np.array([model.jnt_qposadr[j] for j in range(model.njnt) if int(model.jnt_type[j]) == hinge], int)


def _hinge_names(model) -> list[str]:
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    return [model.joint(j).name for j in range(model.njnt) if int(model.jnt_type[j]) == hinge]


def _r(x, n):
    return None if x is None or not np.isfinite(x) else round(float(x), n)


def _round(d: dict, n: int) -> dict:
    return {k: (_r(v, n) if isinstance(v, (float, np.floating)) else v) for k, v in d.items()}
