"""Repair a plan that fails the physics check, then check it again.

Two moves, repeated for a few rounds while the plan still fails:

1. **Rebalance** (balance failures: CoM or ZMP outside the support polygon, a fall) and **ease**
   (a joint that carries no foot, a spine or a shoulder, over its torque limit in a pose it
   holds): re-solve the IK frame by frame with mink (:class:`~humotion.sim.ik.BalanceIK`): a CoM
   task pulling the CoM projection ``support_shrink_m`` inside the support polygon (shifted
   further where the ZMP is outside), frame tasks pinning the stance feet where the plan puts
   them, a posture task toward the original frame, joint limits and, where a pose needs more
   holding torque than a joint has (:mod:`humotion.sim.holding`), a task easing it until the
   joint holds it with ``hold_fraction`` of its limit: a bow too deep for the lower back's
   motor bows less, and the outcome says by how much. Where the robot fell with an ankle's servo
   at its limit (:func:`saturated_ankles`), the next round's CoM target leans ``LEAN_STEP_M``
   further toward that ankle's axis (:func:`lean_toward`), and the outcome says by how much.
2. **Retime** (:func:`humotion.sim.retime.retime`): keep the path, slow it only where the
   check's speed and torque limits force it (time-optimal path parameterisation under the
   servos' limits). Where the ZMP stays outside or the robot falls, the next round caps the
   path speed there (by ``stretch_factor`` more per round, cosine-ramped over
   ``stretch_pad_s``, at most ``max_stretch`` times slower) and retimes again.

The outcome says what changed and by how much; a plan still failing after the last round is
reported as unrepairable (``repaired`` False), never as passed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from humotion.progress import bar
from humotion.sim.check import Validation, check_qpos
from humotion.sim.derivatives import smooth
from humotion.sim.holding import HoldingTorqueTask, held_joints, holding_torques, leg_joints
from humotion.sim.ik import BalanceIK
from humotion.sim.retime import Limits, retime, source_times_of
from humotion.sim.scene import SIDES, SimRobot, build_sim_robot
from humotion.sim.settings import Settings, default_settings
from humotion.sim.support import shrink_target


@dataclass
class Repair:
    """Outcome of :func:`repair`.

    Attributes:
        repaired: True when the final plan passes the check.
        motion: the final plan (a RobotMotion; the input itself when nothing was done).
        before, after: the validations of the input and of the final plan.
        changes: what was changed and by how much (rounds, frames re-solved, joint change,
            CoM shift, duration before/after, stretched segments).
    """

    repaired: bool
    motion: object
    before: Validation
    after: Validation
    changes: dict = field(default_factory=dict)

    @property
    def validation(self) -> Validation:
        """The final plan's validation (alias of ``after``)."""
        return self.after

    @property
    def robot_motion(self):
        """The final plan (alias of ``motion``)."""
        return self.motion

    def summary(self) -> str:
        c = self.changes
        if not c.get("rounds"):
            if self.repaired:
                return "passed as planned; nothing changed"
            return ("UNREPAIRABLE: no repair attempt did better than the plan; remaining: "
                    + "; ".join(self.after.reasons))
        head = "repaired" if self.repaired else "UNREPAIRABLE: still fails after repair"
        parts = [f"{head} in {c['rounds']} round(s)"]
        if c.get("frames_resolved"):
            parts.append(f"re-solved {c['frames_resolved']} frames (joint change max {c['max_joint_change_rad']:.3f} rad, "
                         f"CoM shift max {c['max_com_shift_m'] * 1000:.1f} mm)")
        if c.get("eased"):
            parts.append(eased_text(c["eased"]))
        if c.get("leaned"):
            parts.append(leaned_text(c["leaned"]))
        if c.get("duration_after_s", 0) > c.get("duration_before_s", 0) + 1e-9:
            parts.append(f"slowed {len(c['stretched_segments'])} segment(s): "
                         f"{c['duration_before_s']:.2f}s -> {c['duration_after_s']:.2f}s")
        parts.append(f"CoM margin {self.before.min_margin_m * 1000:.1f} -> {self.after.min_margin_m * 1000:.1f} mm, "
                     f"torque ratio {_ratio(self.before.max_torque_ratio)} -> {_ratio(self.after.max_torque_ratio)}")
        if not self.repaired:
            parts.append("remaining: " + "; ".join(self.after.reasons))
        return "; ".join(parts)

    def to_dict(self) -> dict:
        return {"repaired": self.repaired, "summary": self.summary(), "changes": self.changes,
                "before": self.before.to_dict(), "after": self.after.to_dict()}


# A fall with an ankle servo at its limit: each round moves the CoM target this much further
# toward the ankle's axis. dm_control's CMU 2020 bowed with its 20 N m ankles at 0.65 of their
# limit in the plan's inverse dynamics, but the servos above them sag under the bow's load, its
# CoM drifted 15-25 mm further forward in physics, the ankles ran at their limit and it fell.
LEAN_STEP_M = 0.015
ANKLE_HEIGHT = 0.25  # of the root's height: a leg hinge whose axis lies below this is an ankle's


def saturated_ankles(sim: SimRobot, v: Validation) -> list[int]:
    """Columns of ``sim.joint_names`` of the ankle hinges (leg joints whose anchor lies below
    ``ANKLE_HEIGHT`` of the root's height in the first frame, axis not vertical) whose servo ran
    at its torque limit in the playback of ``v``, where that playback fell."""
    at_limit = _at_limit_in_fall(sim, v)
    if not at_limit.any():
        return []
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = v.playback.qpos[0]
    mujoco.mj_kinematics(m, d)
    floor = float(m.geom_pos[sim.floor_geom, 2])
    low = floor + ANKLE_HEIGHT * (float(d.xpos[sim.root_body, 2]) - floor)
    out = []
    for k in leg_joints(sim):
        j = m.joint(sim.joint_names[k]).id
        if (at_limit[k] and int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE) and d.xanchor[j, 2] < low
                and abs(d.xaxis[j, 2]) < 0.7):
            out.append(k)
    return out


def _at_limit_in_fall(sim: SimRobot, v: Validation) -> np.ndarray:
    """(J,) bool: the joints whose servo ran at its (finite) torque limit in the playback of
    ``v``, where that playback fell; all False otherwise."""
    pb = v.playback
    if v.fell_at_s is None or pb is None or not len(pb.actuator_force):
        return np.zeros(len(sim.joint_names), bool)
    return np.abs(pb.actuator_force).max(0) >= sim.force_limits * (1 - 1e-3)


def lean_toward(sim: SimRobot, qpos: np.ndarray, cols: list[int], com_xy: np.ndarray, reach: float) -> np.ndarray:
    """(T, 2) CoM shifts for the plan ``qpos`` (T, nq) with CoM projections ``com_xy`` (T, 2):
    toward the floor line under each joint of ``cols``' axis (the line where its load's weight
    has no lever), at most ``reach`` metres, averaged over the joints."""
    m = sim.model
    d = mujoco.MjData(m)
    ids = [m.joint(sim.joint_names[k]).id for k in cols]
    out = np.zeros((len(qpos), 2))
    for t, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        for j in ids:
            n = np.cross(d.xaxis[j], [0.0, 0.0, 1.0])[:2]  # horizontal, across the axis
            n /= max(np.linalg.norm(n), 1e-9)
            off = float(n @ (com_xy[t] - d.xanchor[j, :2]))
            out[t] -= np.sign(off) * min(reach, abs(off)) * n
    return out / max(len(ids), 1)


def _has(reasons, *prefixes) -> bool:
    return any(r.startswith(prefixes) for r in reasons)


def most_eased(eased: dict, among=None) -> str:
    """The joint of :func:`rebalance`'s ``eased`` figures whose pose needed the most of its limit
    (of the joints ``among``, where any of them was eased)."""
    names = [j for j in (among or ()) if j in eased] or list(eased)
    return max(names, key=lambda k: eased[k]["needed_nm"] / eased[k]["limit_nm"])


def eased_text(eased: dict) -> str:
    """One line for :func:`rebalance`'s ``eased`` figures: which joint's pose was eased, and how."""
    j = most_eased(eased)
    e = eased[j]
    more = f" ({len(eased) - 1} more joint(s) eased)" if len(eased) > 1 else ""
    return (f"eased {e['frames']} frames the robot cannot hold: {j} needed {e['needed_nm']:.3g} N m of its "
            f"{e['limit_nm']:.3g} N m, now {e['holds_nm']:.3g}{more}")


def leaned_text(leaned: dict) -> str:
    """One line for the repair's ``changes["leaned"]``: how far the CoM target leant toward which ankles."""
    return (f"CoM target leant up to {leaned['max_m'] * 1000:.0f} mm toward {', '.join(leaned['joints'])} "
            "(at their torque limit in a physics playback that fell)")


def overloaded_holds(sim: SimRobot, qpos: np.ndarray, v: Validation, settings: Settings) -> dict[int, float]:
    """Column of ``sim.joint_names`` -> holding-torque target (N m) for each joint that carries
    no foot, went over its torque limit in the check ``v`` and needs, in some pose of ``qpos``
    (T, nq), more than ``hold_fraction`` of its limit just to hold it (not only to move)."""
    over = _held_over_limit(sim, v, settings)
    if not over:
        return {}
    target = settings.repair.hold_fraction * sim.force_limits[over]
    need = np.abs(holding_torques(sim, qpos, over)).max(0)
    return {k: float(t) for k, t, n in zip(over, target, need) if n > t}


def _held_over_limit(sim: SimRobot, v: Validation, settings: Settings) -> list[int]:
    """Columns of the joints that carry no foot and went over their torque limit in ``v``: in
    the plan's inverse dynamics, or in physics, where a servo ran at its limit in a playback that fell."""
    ratio = v.feasibility.torque_ratio
    limited = [k for k in held_joints(sim) if np.isfinite(sim.force_limits[k])]
    over = [k for k in limited if np.nanmax(ratio[:, k], initial=0.0) > settings.torque_ratio_max * (1 + 1e-3)]
    at_limit = _at_limit_in_fall(sim, v)
    return over + [k for k in limited if k not in over and at_limit[k]]


def tighten_holds(sim: SimRobot, hold: dict[int, float], base: np.ndarray, v: Validation, settings: Settings) -> None:
    """After a round whose plan ``base`` (T, nq) still failed ``v``: a joint eased already and
    still over its limit (the motion's own torque, or a servo's sag under its load in physics,
    on top of holding) holds 10 % less next round; one newly over (the CoM moved) joins at
    ``hold_fraction`` of its limit. In place."""
    over = _held_over_limit(sim, v, settings)
    if not over:
        return
    now = np.abs(holding_torques(sim, base, over)).max(0)
    for k, n in zip(over, now):
        target = settings.repair.hold_fraction * float(sim.force_limits[k])
        if k in hold:
            hold[k] = min(hold[k], 0.9 * float(n))
        elif n > target:
            hold[k] = target


def rebalance(sim: SimRobot, qpos: np.ndarray, fps: float, validation: Validation, inset: float,
              ik: BalanceIK, hold: dict[int, float] | None = None,
              lean: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """(T, nq) plan with the CoM pulled ``inset`` inside the support polygon on every frame
    (and further where the ZMP is outside), stance feet pinned, posture kept near the plan;
    ``hold``: column of ``sim.joint_names`` -> holding torque (N m) not to exceed
    (:func:`overloaded_holds`): the frames that need more are eased; ``lean``: (T, 2) metres the
    CoM target moves first (:func:`lean_toward`), kept inside the polygon."""
    b = validation.balance
    T = len(qpos)
    # Where the plan leaves the floor (a hop), hold the feet where they last stood: the robot
    # cannot jump, but it can stay on its feet.
    feet_at, polygons, last_feet, last_poly = [], [], None, None
    for t, s in enumerate(b.supports):
        if s.feet:
            last_feet = {side: ik.foot_pose(qpos[t], side) for side in s.feet}
            last_poly = s.polygon
            feet_at.append({side: last_feet[side] for side in s.feet})
            polygons.append(s.polygon)
        else:
            feet_at.append(last_feet)
            polygons.append(last_poly)
    shift = np.zeros((T, 2))
    for t in range(T):
        poly = polygons[t]
        if poly is None or len(poly) == 0:
            continue
        need_com = shrink_target(b.com[t, :2], poly, inset) - b.com[t, :2]
        need_zmp = shrink_target(b.zmp[t], poly, 0.5 * inset) - b.zmp[t]
        want = b.com[t, :2] + (need_com if np.linalg.norm(need_com) >= np.linalg.norm(need_zmp) else need_zmp)
        if lean is not None:
            want = want + lean[t]
        # Moving the CoM to drag a dynamic ZMP back must not push the CoM itself out.
        shift[t] = shrink_target(want, poly, inset) - b.com[t, :2]
    # A smooth shift: a jump in the CoM target would itself move the ZMP.
    shift = smooth(shift, fps, 0.3)
    airborne = np.array([not s.feet and feet_at[t] is not None for t, s in enumerate(b.supports)])
    todo = (np.linalg.norm(shift, axis=1) > 1e-4) | airborne
    cols = sorted(hold or {})
    task, heavy = None, np.zeros(T, bool)
    if cols:
        limits = np.array([hold[k] for k in cols])
        task = HoldingTorqueTask(sim.model, [sim.model.joint(sim.joint_names[k]).id for k in cols], limits,
                                 ik.settings.hold_cost)
        needed = holding_torques(sim, qpos, cols)
        heavy = np.array([task.aim(n) for n in needed])
        todo |= heavy
    out = qpos.copy()
    solved = 0
    for t in range(T):
        if not todo[t]:
            continue
        # Start from the plan's own frame: no lag behind a fast plan, only the CoM moves. An
        # eased frame after an eased frame starts from its solution: the same way down.
        feet = feet_at[t] or {side: ik.foot_pose(qpos[t], side) for side in SIDES}
        start = qpos[t]
        if heavy[t]:
            task.aim(needed[t])
            if t > 0 and heavy[t - 1]:
                start = out[t - 1]
        out[t] = ik.solve(start, qpos[t], com_xy=b.com[t, :2] + shift[t], feet=feet,
                          hold=task if heavy[t] else None)
        solved += 1
    # Frames are solved one by one; smooth the correction (not the plan) so the solves'
    # frame-to-frame jitter adds no speed or acceleration of its own.
    out = qpos + smooth(out - qpos, fps, 0.2)
    if sim.has_free_joint:
        out[:, 3:7] /= np.linalg.norm(out[:, 3:7], axis=1, keepdims=True)
    joint_change = np.abs(out[:, sim.qpos_adr] - qpos[:, sim.qpos_adr])
    com_new = np.array([ik.com(q)[:2] for q in out[todo]]) if solved else np.zeros((0, 2))
    com_shift = np.linalg.norm(com_new - b.com[todo, :2], axis=1) if solved else np.zeros(0)
    info = {"frames": solved, "max_joint_change_rad": float(joint_change.max(initial=0.0)),
            "mean_joint_change_rad": float(joint_change.mean()) if joint_change.size else 0.0,
            "max_com_shift_m": float(com_shift.max(initial=0.0))}
    if cols:
        after = np.abs(holding_torques(sim, out, cols)).max(0)
        info["eased"] = {sim.joint_names[k]: {"needed_nm": float(n), "holds_nm": float(a),
                                              "limit_nm": float(sim.force_limits[k]), "frames": int(heavy.sum())}
                         for k, n, a in zip(cols, np.abs(needed).max(0), after)}
    return out, info


def _offending_frames(v: Validation, fps: float, settings: Settings) -> np.ndarray:
    f = v.feasibility
    tol = 1.0 + 1e-3
    mask = (f.torque_ratio > settings.torque_ratio_max * tol).any(1) | (f.speed_ratio > settings.speed_ratio_max * tol).any(1)
    mask |= v.balance.zmp_margin < settings.zmp_margin_m
    if v.fell_at_s is not None:  # the second before a fall
        i = int(round(v.fell_at_s * fps))
        mask[max(0, i - int(fps)): i + 1] = True
    return mask


def repair_qpos(sim: SimRobot, qpos: np.ndarray, fps: float, settings: Settings | None = None,
                before: Validation | None = None, progress: bool = False) -> tuple[np.ndarray, Validation, Validation, dict]:
    """:func:`repair` on model qpos (T, nq); returns (qpos, before, after, changes).
    ``progress``: a bar over the rounds (:func:`humotion.progress.bar`)."""
    settings = settings or default_settings()
    rs = settings.repair
    before = before or check_qpos(sim, qpos, fps, settings)
    changes = {"rounds": 0, "frames_resolved": 0, "max_joint_change_rad": 0.0, "max_com_shift_m": 0.0,
               "duration_before_s": len(qpos) / fps, "duration_after_s": len(qpos) / fps,
               "stretched_segments": []}
    if before.passed:
        return qpos, before, before, changes
    ik = BalanceIK(sim, rs)
    limits = Limits.of_check(sim, settings)
    original = np.asarray(qpos, float)
    T = len(original)
    cap = np.ones(T)
    balance_issue = _has(before.reasons, "CoM", "ZMP", "fell", "no foot")
    hold = overloaded_holds(sim, original, before, settings)
    ankles = saturated_ankles(sim, before)
    leans = int(bool(ankles))  # rounds the CoM target has leant toward the ankles
    best = (_score(before), original, before, dict(changes))
    with bar(rs.max_rounds, "repair", "round", enabled=progress) as rounds:
        for rnd in range(rs.max_rounds):
            rounds.update(1)
            changes["rounds"] = rnd + 1
            # Every round starts from the original plan (stance feet where it puts them), with a
            # wider inset than the last, and caps the path speed (more) where it still failed.
            base = original
            lean = None
            if leans:
                lean = lean_toward(sim, original, ankles, before.balance.com[:, :2], LEAN_STEP_M * leans)
                changes["leaned"] = {"joints": [sim.joint_names[k] for k in ankles],
                                     "max_m": float(np.linalg.norm(lean, axis=1).max(initial=0.0))}
            if balance_issue or hold or leans:
                base, info = rebalance(sim, original, fps, before, rs.support_shrink_m * 1.25 ** rnd, ik, hold, lean)
                changes.update(frames_resolved=info["frames"], max_joint_change_rad=info["max_joint_change_rad"],
                               mean_joint_change_rad=info["mean_joint_change_rad"], max_com_shift_m=info["max_com_shift_m"],
                               eased=info.get("eased", {}))
            timed = retime(sim, base, fps, limits, cap=cap, settings=settings, zmp_margin=0.0)
            current = timed.qpos
            v = check_qpos(sim, current, fps, settings)
            changes.update(duration_after_s=len(current) / fps, stretched_segments=timed.segments)
            if _score(v) > best[0]:
                best = (_score(v), current, v, {**changes, "_source_times": timed.source_time_s})
            if v.passed:
                break
            # Slowing can expose a balance problem (resampled frames between a foot's lift-off
            # and touch-down): rebalance from the next round on.
            balance_issue = balance_issue or _has(v.reasons, "CoM", "ZMP", "fell", "no foot")
            tighten_holds(sim, hold, base, v, settings)
            now = saturated_ankles(sim, v)
            if now:
                ankles += [k for k in now if k not in ankles]
                leans += 1
            mask_new = _offending_frames(v, fps, settings)
            if not mask_new.any():
                continue
            # Offending frames of the retimed plan, back on the original time line.
            src = np.clip(np.round(timed.source_time_s[mask_new] * fps).astype(int), 0, T - 1)
            mask = np.zeros(T, bool)
            mask[src] = True
            cap = np.maximum(cap / slow_down(T, fps, mask, rs.stretch_factor, rs.stretch_pad_s), 1.0 / rs.max_stretch)
    _, current, v, changes = best
    return current, before, v, changes


def slow_down(T: int, fps: float, mask: np.ndarray, factor: float, pad_s: float) -> np.ndarray:
    """(T,) slow-down factors: ``factor`` on the True frames of ``mask`` (T,) and ``pad_s`` on
    each side of them, with a cosine ramp back to 1 over another ``pad_s``."""
    f = np.ones(T)
    hit = np.flatnonzero(np.asarray(mask, bool))
    if len(hit) == 0:
        return f
    pad = max(int(round(pad_s * fps)), 1)
    dist = np.min(np.abs(np.arange(T)[:, None] - hit[None, :]), axis=1).astype(float)
    w = np.clip(1.0 - (dist - pad) / pad, 0.0, 1.0)
    w = np.where(w < 1.0, 0.5 - 0.5 * np.cos(np.pi * w), 1.0)
    return 1.0 + (factor - 1.0) * w


def _score(v: Validation) -> tuple:
    """Order of preference between attempts: passes, stays up, fewer failures, larger margin."""
    return (v.passed, v.dynamic_passed, -len(v.reasons), v.min_margin_m)


def repair(robot_motion, robot, settings: Settings | None = None, before: Validation | None = None,
           progress: bool = False) -> Repair:
    """Repair ``robot_motion`` on ``robot`` where it fails the check; see the module doc.
    ``progress``: a bar over the repair's rounds."""
    sim = build_sim_robot(robot, settings)
    q0 = sim.model_qpos(robot_motion)
    q, before, after, changes = repair_qpos(sim, q0, robot_motion.fps, settings, before, progress)
    if changes["rounds"] == 0 or q is q0:  # passed as planned, or no attempt did better
        changes.pop("_source_times", None)
        return Repair(after.passed, robot_motion, before, after, changes)
    src_t = changes.pop("_source_times", None)
    meta = dict(robot_motion.meta, repaired=after.passed, repair_changes=changes)
    if src_t is not None and changes["duration_after_s"] > changes["duration_before_s"]:
        meta["source_time_s"] = np.round(source_times_of(robot_motion, src_t), 5).tolist()
    motion = sim.robot_motion(q, robot_motion.fps, meta=meta)
    return Repair(after.passed, motion, before, after, changes)


def _ratio(value) -> str:
    return "not measured" if value is None else f"{value:.2f}"
