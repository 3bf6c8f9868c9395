"""`humotion robot-config ROBOT.xml --verify`: does a (proposed) config work on its robot?

Retargets the bundled verify motions (``humotion/assets/verify/``: stand, T-pose, arms up, bow,
a 2 s walk; no ../shared needed), checks each in physics (:func:`humotion.sim.check.check`) and
judges each clip on:

* upright: the robot's trunk axis (its standing feet -> head direction, carried by the pelvis
  target frame; the frame's own axes do not matter) within 10 deg of the human's;
* feet on the floor: in the human's contact frames the robot's feet are held (contact
  coverage >= 0.8) with their lowest point within 20 mm of the floor;
* arms: each shoulder -> wrist direction within 15 deg of the human's (every frame); where the
  retarget ran at a joint's speed limit (the arms lag because the servos cannot keep up, not
  because a frame is mapped wrong), the arms are judged on the clip played ``SLOWER`` times
  slower, and a note gives the figure at the clip's own speed;
* self-collision: 0 frames over all geom pairs that can collide;
* torque compared: every joint has a force limit the torque check compares against;
* physics: the check's verdict (balance, torques, speeds, no fall) on the stand and the
  gestures (T-pose, arms up, bow); on the walk it is shown, not judged: a raw retarget of a human walk is
  not a plan (``humotion plan`` repairs and retimes it), and its failing says little about the config.
  A gesture whose raw retarget fails is then planned the way ``humotion plan`` plans a motion
  (:func:`as_planned`: retimed to the servos' speed and torque limits, repaired where it still
  fails) and judged on that; the physics cell says so ("passed, retimed 1.07x") and a note gives
  the raw retarget's failure. A repair moves the pose (the CoM over the feet, a pose eased to what
  the motors hold): the trunk and the arms of a repaired gesture are judged on the plan, frame by
  asked frame, and where only the plan's figure fails the row says what moved it. The stand is judged as it is: it is the config's own reference
  pose, and a stand that needs a repair is a config to fix.
  Where the feet touch the floor at points only (balls: no sole area, :func:`sole_areas`), a
  failing still pose says so in one line: no config makes such a model stand still on servos;
  where a joint needs more torque than the MJCF's own motor gives (:func:`over_motor_limit`),
  the line gives both figures: no config makes that motor stronger.

A figure that could not be measured fails its row with the reason (never a pass). Each failing
row says what to change in the config. What only the MJCF itself stops (a gesture the plan eased
to what a motor holds, an arm its joint ranges stop short) is the robot's limit, not the
config's: it does not fail the row, which reads "yes, robot-limited" and says what stops it and
by how much (``Row.limits``). Its plan must still pass the physics check.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

from humotion.motion.canonical import CANONICAL_INDEX
from humotion.motion.rotations import matrix_from_quat
from humotion.retarget.robots import Robot, body_of, frame_type_of

VERIFY_DIR = Path(__file__).resolve().parents[1] / "assets" / "verify"
CLIPS = ("stand", "t-pose", "arms-up", "bow", "walk")
UPRIGHT_DEG = 10.0
ARM_DEG = 15.0
# An arm whose best static pose is within this of the retarget's is as near as its ranges allow.
REACH_TOLERANCE_DEG = 5.0
AT_LIMIT_RAD = 0.02
COVERAGE_MIN = 0.8
FOOT_HEIGHT_MM = 20.0
ARMS = {"l": ("l_shoulder", "l_wrist"), "r": ("r_shoulder", "r_wrist")}
LOCOMOTION = ("walk",)  # the physics verdict of a raw retargeted walk is shown, not judged
STILL = ("stand",)  # judged as retargeted: the config's own reference pose
# A retarget whose joints reach this share of their speed limit is speed-bound: its arms are
# judged on the clip played SLOWER times slower (the Menagerie OP3's XM430s at 4.61 rad/s kept
# its arms 14-15 deg behind a human walk's swing with every leg joint at its limit).
SPEED_BOUND = 0.99
SLOWER = 2.0


# -- measures ------------------------------------------------------------------------------------

def _frame_rotations(robot: Robot, qpos: np.ndarray, name: str, kind: str | None) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3) positions and (T, 3, 3) rotations of robot frame ``name`` over ``qpos`` (T, nq)."""
    from humotion.retarget.targets import frame_pose

    m = robot.model
    d = mujoco.MjData(m)
    kind = frame_type_of(m, name, kind)
    pos, rot = [], []
    for q in qpos:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        p, r = frame_pose(m, d, name, kind)
        pos.append(p)
        rot.append(r)
    return np.array(pos), np.array(rot)


def _angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(T,) angles in degrees between unit-normalised rows of ``a`` and ``b`` (T, 3)."""
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-12)
    b = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-12)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


def standing_up(robot: Robot) -> np.ndarray:
    """(3,) the robot's own up in its standing reference pose: feet (sole frames' midpoint) to
    head target, unit; world z where the config maps no head. A robot turned wrong by its
    ``frame:`` (lying on its side) has this horizontal."""
    from humotion.retarget.targets import zero_pose_frames

    head = robot.config.target("head")
    if head is None or not robot.config.feet:
        return np.array([0.0, 0.0, 1.0])
    zero = zero_pose_frames(robot)
    up = zero[head.frame][0] - np.mean([zero[f.frame][0] for f in robot.config.feet], axis=0)
    return up / np.linalg.norm(up)


def trunk_tilt(robot: Robot, qpos: np.ndarray, targets) -> tuple[np.ndarray, np.ndarray]:
    """Trunk tilt of the robot against the human's, frame by frame.

    The robot's trunk axis is its standing feet -> head direction (:func:`standing_up`) carried
    by the pelvis target frame's rotation since the standing reference pose; so the frame's own
    axes (a site whose z is not up) do not matter, while a robot that lies on its side in its
    reference pose reads 90 deg. The human's is world z carried by the pelvis target's
    orientation (from the hips and spine, relative to the same reference).

    Args:
        qpos: (T, nq) the retargeted motion; targets: its :class:`~humotion.retarget.targets.Targets`.
    Returns:
        (error (T,), human (T,)): degrees between the robot's and the human's trunk axis, and the
        human's own tilt from vertical.
    """
    from humotion.retarget.targets import zero_pose_frames

    spec = robot.config.target("pelvis")
    _, rot = _frame_rotations(robot, qpos, spec.frame, spec.frame_type)
    rest = zero_pose_frames(robot)[spec.frame][1]
    z = np.array([0.0, 0.0, 1.0])
    robot_axis = rot @ (rest.T @ standing_up(robot))
    target = next(f for f in targets.frames if f.joint == "pelvis")
    human_axis = matrix_from_quat(target.pose[:, :4]) @ (rest.T @ z)
    return _angle_deg(robot_axis, human_axis), _angle_deg(human_axis, np.tile(z, (len(human_axis), 1)))


def arm_error(robot: Robot, qpos: np.ndarray, human: np.ndarray) -> dict[str, np.ndarray | None]:
    """side -> (T,) degrees between the robot's shoulder -> wrist direction in ``qpos`` (T, nq)
    and the human's in ``human`` (T, 21, 3); None where the config maps no shoulder and wrist on
    that side."""
    out: dict[str, np.ndarray | None] = {}
    for side, (a, b) in ARMS.items():
        ta, tb = robot.config.target(a), robot.config.target(b)
        if ta is None or tb is None:
            out[side] = None
            continue
        pa, _ = _frame_rotations(robot, qpos, ta.frame, ta.frame_type)
        pb, _ = _frame_rotations(robot, qpos, tb.frame, tb.frame_type)
        out[side] = _angle_deg(pb - pa, human[:, CANONICAL_INDEX[b]] - human[:, CANONICAL_INDEX[a]])
    return out


# -- the table -----------------------------------------------------------------------------------

@dataclass
class Row:
    """One clip's sanity figures; ``failures``: (what failed, what to change in the config);
    ``limits``: (what the robot's own MJCF stops, what would change that): a gesture the plan
    eased to what a motor holds, an arm its joint ranges stop; no config change helps, so they
    do not fail the row, and the table says the row passes limited by the robot;
    ``notes``: what was seen but is not a config criterion."""

    clip: str
    figures: dict = field(default_factory=dict)
    failures: list[tuple[str, str]] = field(default_factory=list)
    limits: list[tuple[str, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures


def _fmt(x, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


SOLE_AREA_MIN_M2 = 1e-4  # 1 cm^2: a foot with less stands on a point or a line


def _on_points(soles: dict[str, float]) -> list[str]:
    """The sides whose sole (:func:`sole_areas`) is a point or a line."""
    return [s for s, area in soles.items() if area < SOLE_AREA_MIN_M2]


def sole_areas(robot: Robot) -> dict[str, float]:
    """side -> area (m^2) of each foot's sole in the standing reference pose: the convex hull,
    seen from above, of its geoms' lowest points (box faces, capsule ends, sphere bottoms)
    within 10 mm of the foot's lowest."""
    from humotion.geometry import convex_hull
    from humotion.retarget.frames import bottom_points
    from humotion.retarget.robots import collision_geoms

    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = robot.reference_qpos
    mujoco.mj_kinematics(m, d)
    up = np.array([0.0, 0.0, 1.0])
    out = {}
    for foot in robot.config.feet:
        pts = np.concatenate([bottom_points(m, d, g, up) for n in foot.geoms for g in collision_geoms(m, n) or []])
        pts = pts[pts[:, 2] <= pts[:, 2].min() + 0.01]
        hull = convex_hull(pts[:, :2])
        x, y = hull[:, 0], hull[:, 1]
        out[foot.side] = 0.5 * abs(float(x @ np.roll(y, 1) - y @ np.roll(x, 1))) if len(hull) >= 3 else 0.0
    return out


def verify_clip(robot: Robot, retargeter, motion, sim, settings=None, soles: dict | None = None,
                motors: dict | None = None) -> Row:
    """Retarget ``motion`` with ``retargeter``, check it in physics on ``sim`` (a SimRobot) and
    judge it (see the module docstring); ``soles``: :func:`sole_areas`, ``motors``:
    :func:`mjcf_motor_torques` (each computed when None)."""
    from humotion.sim.check import check

    soles = sole_areas(robot) if soles is None else soles
    motors = mjcf_motor_torques(robot) if motors is None else motors
    res = retargeter(motion)
    row = Row(motion.action or Path(motion.source).stem)
    metrics = res.metrics.to_dict()
    val = check(res.motion, sim, settings)
    planned = None
    if not val.passed and row.clip not in LOCOMOTION + STILL and not _on_points(soles):  # no plan makes those stand
        planned = as_planned(res.motion, robot, sim, val, settings)
        row.notes.append(f"the raw retarget failed the physics check ({'; '.join(val.reasons[:2])}); "
                         f"{planned.how}")
        val = planned.validation
    # A repair moves the pose (the CoM over the feet, a pose eased to what the motors hold):
    # the trunk and the arms are judged on what the robot would do, asked frame by asked frame.
    moved = planned if planned is not None and planned.repaired else None
    qpos = res.motion.qpos if moved is None else at_asked_frames(planned.motion, sim, len(res.motion.qpos), motion.fps)
    _judge_upright(row, robot, res.motion.qpos, res.targets, motion.fps, qpos, moved)
    _judge_feet(row, metrics)
    key_solver = getattr(retargeter, "key_solver", None)
    before = len(row.failures), len(row.limits)
    _judge_arms(row, robot, res.motion.qpos, res.targets, qpos, moved, key_solver)
    if len(row.failures) + len(row.limits) > sum(before) and moved is None \
            and (metrics.get("max_velocity_ratio") or 0.0) >= SPEED_BOUND:
        _judge_arms_slower(row, robot, retargeter, motion, before, key_solver)
    _judge_self_collision(row, robot, metrics)
    _judge_torque(row, sim)
    _judge_physics(row, val, soles, motors, sim, planned)
    return row


def _judge_arms_slower(row: Row, robot: Robot, retargeter, motion, before: tuple[int, int], key_solver) -> None:
    """The arms of a speed-bound retarget judged again on ``motion`` played :data:`SLOWER` times
    slower: the failures and limits from indices ``before`` on (the arms') are replaced by the
    slower clip's, and a note gives both figures."""
    res = retargeter(replace(motion, fps=motion.fps / SLOWER))
    full = row.figures["arm_deg"]
    scratch = Row(row.clip)
    _judge_arms(scratch, robot, res.motion.qpos, res.targets, res.motion.qpos, None, key_solver)
    row.failures[before[0]:] = scratch.failures
    row.limits[before[1]:] = scratch.limits
    row.figures["arm_deg"] = scratch.figures["arm_deg"]
    row.notes.append(f"arms judged at 1/{SLOWER:g} speed: at the clip's own the joints ran at their speed limits "
                     f"and the arms lagged to {full:.1f} deg off the human's (velocity_limits bound them, not the "
                     f"targets); at 1/{SLOWER:g} speed {_fmt(scratch.figures['arm_deg'], '.1f')} deg")


def at_asked_frames(robot_motion, sim, T: int, fps: float) -> np.ndarray:
    """(T, nq) model qpos of the frames of ``robot_motion`` (a plan, maybe retimed: its
    ``meta["source_time_s"]``) that play each of the T asked frames at ``fps``."""
    from humotion.sim.fidelity import asked_times

    times = asked_times(robot_motion)
    idx = np.argmin(np.abs(times[None, :] - (np.arange(T) / fps)[:, None]), axis=1)
    return sim.model_qpos(robot_motion)[idx]


@dataclass
class Planned:
    """A gesture planned as ``humotion plan`` plans a motion (:func:`as_planned`).

    Attributes:
        motion: the final RobotMotion.
        validation: its check.
        stretch: its duration / the raw retarget's (1.0: not slowed).
        repaired: True when the repair changed the plan (CoM over the feet, a pose eased to what
            the motors hold, slowed where it fell).
        how: one line saying what was done, for the row's note.
        eased: the repair's ``changes["eased"]`` (joint -> needed / holds / limit N m); empty
            where no pose was eased.
    """

    motion: object
    validation: object
    stretch: float
    repaired: bool
    how: str
    eased: dict = field(default_factory=dict)

    def moved(self, robot: Robot | None = None, frame: str | None = None) -> tuple[str, str, bool]:
        """(what moved the pose, what to change, whether the MJCF's own motor is the limit) for a
        figure the plan made fail; of the eased joints, one that moves robot ``frame`` (the
        failing limb's end) is named first."""
        if self.eased:
            from humotion.sim.repair import most_eased

            on_limb = [j for j in self.eased if robot is not None and frame is not None and _moves(robot, j, frame)]
            j = most_eased(self.eased, on_limb)
            e = self.eased[j]
            return (f"the plan eased the pose to what {j}'s {e['limit_nm']:.3g} N m holds (it needed {e['needed_nm']:.3g})",
                    f"no config change: give the MJCF a stronger {j} motor, or ask for less of the gesture", True)
        return ("the repair moved the pose to keep the CoM over the feet",
                "check the reference pose and the feet (feet.*.frame, geoms): a robot that must lean away "
                "from the human's pose to balance it stands on less foot than it looks", False)

    @property
    def label(self) -> str:
        """The physics cell's qualifier: "retimed 1.07x", "repaired, 2.20x" or "unrepaired"."""
        if self.repaired:
            return f"repaired, {self.stretch:.2f}x"
        return f"retimed {self.stretch:.2f}x" if self.stretch > 1.0 else "unrepaired"


def _moves(robot: Robot, joint: str, frame: str) -> bool:
    """Whether ``joint`` of ``robot`` lies on the path from the root to its frame ``frame``."""
    m = robot.model
    b = body_of(m, frame, None)
    body = int(m.jnt_bodyid[m.joint(joint).id])
    while b > 0 and b != body:
        b = int(m.body_parentid[b])
    return b == body


def as_planned(robot_motion, robot: Robot, sim, before, settings=None) -> Planned:
    """``robot_motion`` (a raw retarget failing the check ``before``) retimed along its path to
    the servos' speed and torque limits (:func:`humotion.sim.retime.retime_motion`) and, where
    that still fails, repaired (:func:`humotion.sim.repair.repair`: the CoM pulled over the feet,
    slowed where the ZMP leaves them): the steps ``humotion plan`` takes."""
    from humotion.sim.check import check
    from humotion.sim.repair import eased_text, leaned_text, repair
    from humotion.sim.retime import retime_motion

    timed, info = retime_motion(robot_motion, robot, playback=False, settings=settings)
    val = check(timed, sim, settings)
    stretch = float(info["stretch"])
    binds = sorted({s["limit"] for s in info.get("segments", []) if s.get("limit") != "cap"})
    how = (f"retimed {stretch:.2f}x slower" + (f" where {', '.join(binds[:3])} binds" if binds else "")
           if timed is not robot_motion else "retiming changed nothing")
    if val.passed:
        return Planned(timed, val, stretch, False, how + ": passes")
    fixed = repair(timed, sim, settings, before=val)
    if fixed.motion is timed:
        return Planned(timed, val, stretch, False, how + "; the repair found nothing better")
    changes = fixed.changes
    total = stretch * changes["duration_after_s"] / changes["duration_before_s"]
    shift = changes["max_com_shift_m"] * 1000
    moved = (f"{changes['frames_resolved']} frames re-solved"
             + (f" with the CoM over the feet (CoM moved up to {shift:.0f} mm)" if shift >= 1 else "") + ", "
             if changes["frames_resolved"] else "slowed where it failed, ")
    if changes.get("eased"):
        moved += eased_text(changes["eased"]) + ", "
    if changes.get("leaned"):
        moved += leaned_text(changes["leaned"]) + ", "
    how += f"; repaired: {moved}{total:.2f}x the raw duration" + (": passes" if fixed.repaired else "")
    return Planned(fixed.motion, fixed.after, total, True, how, changes.get("eased") or {})


def _judge_upright(row: Row, robot: Robot, raw: np.ndarray, targets, fps: float, planned: np.ndarray,
                   moved: Planned | None) -> None:
    """Trunk of the plan ``planned`` (T, nq), the retarget ``raw`` where no repair ``moved`` it."""
    tilt, human = trunk_tilt(robot, planned, targets)
    row.figures.update(tilt_deg=float(tilt.max()), human_tilt_deg=float(human.max()))
    if tilt.max() <= UPRIGHT_DEG:
        return
    what = f"trunk {tilt.max():.0f} deg off the human's (at {int(tilt.argmax()) / fps:.1f} s)"
    retargeted = trunk_tilt(robot, raw, targets)[0].max() if moved is not None else None
    if retargeted is not None and retargeted <= UPRIGHT_DEG:
        why, change, robot_limit = moved.moved()
        (row.limits if robot_limit else row.failures).append((f"{what} as planned ({retargeted:.0f} as retargeted): {why}",
                                                              change))
        return
    row.failures.append((what, ("check `frame:` (which way is up and forward) and the pelvis target's site `quat`; "
                                "a robot lying on its side has the wrong up axis")))


def _judge_feet(row: Row, metrics: dict) -> None:
    coverage, height = metrics["contact_coverage"], metrics["contact_height_max_mm"]
    row.figures.update(coverage=coverage, foot_height_mm=height)
    why = (metrics.get("not_measured") or {}).get("contact_coverage")
    if coverage is None or coverage < COVERAGE_MIN:
        row.failures.append((
            f"feet held in {_fmt(coverage, '.2f')} of the human's contact frames" + (f" ({why})" if why else ""),
            ("check feet.*.frame (a site on the sole, level in the standing pose), feet.*.geoms and "
            "`contact: {height, speed}`; a zero pose that does not stand needs `reference_pose`")))
    elif height is None or height > FOOT_HEIGHT_MM:
        row.failures.append((f"a held foot {_fmt(height, '.0f')} mm above the floor",
                             "the sole site must sit on the foot's lowest face: move feet.*.frame's site down"))


def _judge_arms(row: Row, robot: Robot, raw: np.ndarray, targets, planned: np.ndarray,
                moved: Planned | None, key_solver=None) -> None:
    """Arms of the plan ``planned`` (T, nq), the retarget ``raw`` where no repair ``moved`` it. An
    arm off the human's as far as its best static pose (``key_solver``'s) is out of the MJCF's
    joint ranges, and the row says so instead of pointing at the frames."""
    arms = {s: v for s, v in arm_error(robot, planned, targets.human).items() if v is not None}
    worst = max(arms, key=lambda s: arms[s].max(), default=None)
    row.figures["arm_deg"] = None if worst is None else float(arms[worst].max())
    retargeted = None
    if moved is not None and worst is not None and arms[worst].max() > ARM_DEG:
        retargeted = float(arm_error(robot, raw, targets.human)[worst].max())
    if worst is None:
        row.failures.append(("no arm mapped (shoulder and wrist)",
                             "map targets.l_shoulder / l_wrist and r_shoulder / r_wrist"))
    elif retargeted is not None and retargeted <= ARM_DEG:
        why, change, robot_limit = moved.moved(robot, robot.config.target(ARMS[worst][1]).frame)
        (row.limits if robot_limit else row.failures).append((
            f"{worst} arm {arms[worst].max():.0f} deg off the human's as planned ({retargeted:.0f} as retargeted): {why}",
            change))
    elif arms[worst].max() > ARM_DEG:
        t = int(np.argmax(arms[worst]))
        stops = [] if key_solver is None else arm_stops(robot, key_solver, planned[t], worst)
        nearest = None if not stops else reachable_arm_deg(robot, key_solver, targets, t, worst)
        if nearest is not None and nearest >= arms[worst][t] - REACH_TOLERANCE_DEG:
            row.limits.append((
                f"{worst} arm {arms[worst].max():.0f} deg off the human's: out of the arm's reach ("
                + ", ".join(f"{j} at its {v:+.2f} rad limit" for j, v in stops)
                + f" at frame {t}; a static solve of that frame from every seed comes no nearer: {nearest:.0f} deg)",
                "no config change: the MJCF's joint ranges stop the arm there; widen them if the real robot "
                "reaches further"))
        else:
            row.failures.append((
                f"{worst} arm {arms[worst].max():.0f} deg off the human's",
                (f"check targets.{worst}_shoulder / {worst}_wrist frames (left and right swapped? then `frame:` "
                 "faces backwards) and the arm joints' ranges")))


def reachable_arm_deg(robot: Robot, key_solver, targets, t: int, side: str) -> float:
    """Degrees between the human's ``side`` shoulder -> wrist direction at frame ``t`` of
    ``targets`` and the robot's in the best static IK solution of that frame from every seed of
    ``key_solver`` (a :class:`humotion.retarget.keyposes.KeyPoseSolver`)."""
    keys = key_solver.solve(targets, np.array([t]), human=targets.human)
    return float(arm_error(robot, keys.qpos, targets.human[t:t + 1])[side][0])


def arm_stops(robot: Robot, key_solver, q: np.ndarray, side: str) -> list[tuple[str, float]]:
    """[(joint, value)] of the ``side`` arm's hinges (``key_solver.arms``) within
    :data:`AT_LIMIT_RAD` of a range end in ``q`` (nq,)."""
    m, arm = robot.model, set(key_solver.arms.get(side, np.zeros(0, int)).tolist())
    out = []
    for j in range(m.njnt):
        adr = int(m.jnt_qposadr[j])
        if adr in arm and m.jnt_limited[j] and min(q[adr] - m.jnt_range[j][0], m.jnt_range[j][1] - q[adr]) < AT_LIMIT_RAD:
            out.append((m.joint(j).name, float(q[adr])))
    return out


def configured_pair(robot: Robot, a: str, b: str) -> bool:
    """Whether bodies (or geoms) ``a`` and ``b`` are one of the config's collision pairs."""
    return any((a in x and b in y) or (b in x and a in y) for x, y in robot.config.collision_pairs)


def _judge_self_collision(row: Row, robot: Robot, metrics: dict) -> None:
    frames = metrics["self_collision_frames"]
    row.figures["self_collision_frames"] = frames
    if frames is not None and frames == 0:
        return
    if frames is None:
        why = (metrics.get("not_measured") or {}).get("self_collision_frames", "no value")
        row.failures.append((f"self-collision not measured: {why}",
                             "no config change checks it: the MJCF's limbs have no geoms that collide (an MJX "
                             "'feet only' model collides its feet with the floor and nothing else); verify the "
                             "MJCF whose limbs have collision geoms (the same robot's full model), or add them"))
        return
    worst = metrics.get("self_collision_worst") or []
    if not worst:
        row.failures.append((f"self-collision in {frames:d} frames", "see retarget_metrics.json"))
        return
    # The config pairs bodies (or geoms).
    known = [w for w in worst if configured_pair(robot, *w["bodies"]) or configured_pair(robot, *w["geoms"])]
    new = [w for w in worst if w not in known]
    what = f"self-collision in {_fmt(frames, 'd')} frames"
    if new:
        row.failures.append((what, "add these pairs to collision_pairs: " + ", ".join("-".join(w["geoms"]) for w in new)))
    if known:
        pairs = ", ".join(f"{'-'.join(w['geoms'])} ({w['depth_mm']:.0f} mm deep)" for w in known)
        row.failures.append((what if not new else f"configured pairs touching: {pairs}",
                             f"{pairs} {'are' if len(known) > 1 else 'is'} in collision_pairs already, and the IK "
                             "could not keep them apart: the human's hands or legs pass where the robot's body is "
                             "(wider hips, shorter arms); raise ik.collision_margin, or give the pair's limb a "
                             "reference_pose out of the way"))


def _judge_torque(row: Row, sim) -> None:
    limits = sim.torque_limits
    missing = [j for j, v in limits.items() if v["limit_nm"] is None]
    row.figures.update(torque_compared=f"{len(limits) - len(missing)}/{len(limits)}", all_torques_compared=not missing)
    from humotion.sim.actuators import UNREAL_FORCE

    unreal = {j: v["limit_nm"] for j, v in limits.items() if v["limit_nm"] is not None and v["limit_nm"] >= UNREAL_FORCE}
    if unreal and row.clip == CLIPS[0]:  # said once, on the first clip: it holds for every clip
        worst = max(unreal, key=unreal.get)
        row.notes.append(f"torque compared on {len(unreal)} joints against limits beyond any humanoid's motor ({worst}: "
                         f"{unreal[worst]:.4g} N m, {limits[worst]['source']}): the check passes them whatever they carry; "
                         "put your motors' peak torques in actuators.joints.*.force")
    if missing:
        row.failures.append((
            (f"torque not compared on {len(missing)} joints ({', '.join(missing[:4])}"
            f"{', ...' if len(missing) > 4 else ''}): {limits[missing[0]]['source']}"),
            (f"give {missing[0]}'s position actuator a forcerange in the MJCF (the config's `actuators:` "
            "serve only joints without a position servo)")))


def mjcf_motor_torques(robot: Robot) -> dict[str, float]:
    """joint -> the largest torque (N m) the MJCF's own actuators give it (a motor's ctrlrange x
    gear or forcerange, a servo's forcerange; :func:`humotion.sim.actuators.joint_force_limits`);
    joints the MJCF gives no bounded actuator are left out."""
    from humotion.sim.actuators import joint_force_limits

    return joint_force_limits(robot.spec())


def over_motor_limit(val, motors: dict[str, float]) -> list[tuple[str, float, float]]:
    """(joint, torque needed N m, MJCF motor torque N m) for each joint whose torque in the check
    ``val`` went over a limit that is its MJCF motor's own (the config did not lower it), most
    over first: no config makes that motor stronger. Empty where the plan's CoM leaves the
    support polygon (then the balance fails, whatever the motors)."""
    if not (val.min_margin_m is not None and val.min_margin_m >= 0):
        return []  # the CoM left the feet: the balance, not a motor, is what fails
    out = []
    for j, ratio in (val.torque_ratio_per_joint or {}).items():
        limit = (val.torque_limit_per_joint or {}).get(j)
        if ratio is not None and ratio > 1.0 and limit is not None and j in motors and limit >= motors[j] * (1 - 1e-6):
            out.append((j, ratio * limit, motors[j]))
    return sorted(out, key=lambda x: -x[1] / x[2])


def _judge_physics(row: Row, val, soles: dict[str, float], motors: dict[str, float], sim,
                   planned: Planned | None = None) -> None:
    compared = row.figures.pop("all_torques_compared")
    verdict = "passed" if val.passed else "failed"
    row.figures.update(torque_ratio=val.max_torque_ratio if compared else None,
                       physics=verdict if planned is None else f"{verdict}, {planned.label}",
                       stretch=None if planned is None else planned.stretch)
    if val.passed:
        return
    what = ("physics check failed: " if planned is None else f"physics check failed as planned ({planned.label}): ") \
        + "; ".join(val.reasons[:2])
    points = _on_points(soles)
    if row.clip in LOCOMOTION:
        row.notes.append(what + " (a raw retarget of a walk; `humotion plan` repairs and retimes it: not judged)")
    elif points:
        row.failures.append((
            (f"cannot stand: {'both feet touch' if len(points) > 1 else f'the {points[0]} foot touches'} the floor "
             "at a point or a line (sole "
             f"{', '.join(f'{soles[s] * 1e4:.1f}' for s in points)} cm^2), so no still pose balances on servos "
             f"({val.reasons[0]})"),
            "give the feet flat soles in the MJCF (box or mesh geoms); no config change makes this model stand"))
    elif weak := over_motor_limit(val, motors):
        j, need, motor = weak[0]
        row.failures.append((
            (f"the MJCF's own motors cannot do it: {j} needs {need:.1f} N m, its motor gives {motor:.1f} N m "
             f"({need / motor:.2f}x" + (f"; {len(weak) - 1} more joint(s) over their motors" if len(weak) > 1 else "")
             + f") ({'; '.join(val.reasons[:2])})"),
            ("no config change: the check holds each joint to its MJCF motor; give the MJCF stronger motors, "
             + ("or plan the motion (`humotion plan` slows it where a torque binds)" if planned is None else
                f"or ask for less of it: even {planned.label} (as `humotion plan` would) it needs more"))))
    elif lag := servo_lag(val, sim):
        j, err, t = lag
        row.failures.append((
            (f"{what}; the plan balances (CoM {val.min_margin_m * 1000:.0f} mm, ZMP {val.min_zmp_margin_m * 1000:.0f} mm "
             f"inside the feet at the least) but physics does not follow it: {j} {err:+.2f} rad off the plan at t={t:.2f}s"),
            ("compare plan and physics (`humotion play PLAN --side-by-side`): a servo that lags more as its load grows "
             f"wants more kp and damping (actuators.joints.{j}); else slow the motion (`humotion plan` retimes it)")))
    else:
        row.failures.append((what, ("a robot that cannot hold a still pose: raise actuators kp / force (over "
                             "its torque limit or falling), or fix the feet (feet.*.frame, geoms) and the "
                             "reference pose (balance)")))


def servo_lag(val, sim) -> tuple[str, float, float] | None:
    """(joint, error rad, time s) of the largest physics-minus-plan error of a leg joint (on the
    path from the root to a foot: what holds the robot up) until a fall, where the plan itself
    balances (its CoM and ZMP inside the feet throughout): a fall the plan does not explain.
    None otherwise. ``sim``: the SimRobot the check ran on."""
    pb = val.playback
    from humotion.sim.holding import leg_joints

    legs = leg_joints(sim)
    if val.fell_at_s is None or pb is None or not len(pb.joint_error) or not legs or not (
            val.min_margin_m >= 0 and val.min_zmp_margin_m >= 0):
        return None
    err = pb.joint_error[pb.times <= val.fell_at_s][:, legs]
    k, j = np.unravel_index(int(np.argmax(np.abs(err))), err.shape)
    return sim.joint_names[legs[j]], float(err[k, j]), float(pb.times[k])


def load_verify_clips(names=CLIPS) -> list:
    """The bundled verify motions, in order."""
    from humotion.motion.io import load_motion

    return [load_motion(VERIFY_DIR / f"{n}.npz") for n in names]


def verify_robot(robot: Robot, clips=CLIPS, settings=None) -> list[Row]:
    """A :class:`Row` per bundled verify clip for ``robot``."""
    from humotion.retarget.retarget import Retargeter
    from humotion.sim.scene import build_sim_robot

    rt = Retargeter(robot)
    sim = build_sim_robot(robot, settings)
    soles, motors = sole_areas(robot), mjcf_motor_torques(robot)
    return [verify_clip(robot, rt, motion, sim, settings, soles, motors) for motion in load_verify_clips(clips)]


def verdict(row: Row) -> str:
    """The table's ok cell: "yes", "yes, robot-limited" (it passes, but the MJCF's own motors or
    ranges stop part of the gesture) or "NO"."""
    if not row.passed:
        return "NO"
    return "yes, robot-limited" if row.limits else "yes"


def format_table(rows: list[Row]) -> str:
    """The sanity table (markdown) and, below it, each failure with what to change."""
    head = ("clip", "trunk vs human deg", "feet held", "held foot mm", "arms deg", "self-coll frames",
            "torque compared", "peak torque/limit", "physics", "ok")
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        f = r.figures
        out.append(f"| {r.clip} | {f['tilt_deg']:.1f} | {_fmt(f['coverage'], '.2f')} | "
                   f"{_fmt(f['foot_height_mm'], '.0f')} | {_fmt(f['arm_deg'], '.1f')} | "
                   f"{_fmt(f['self_collision_frames'], 'd')} | {f['torque_compared']} | "
                   f"{_fmt(f['torque_ratio'], '.2f')} | {f['physics']} | {verdict(r)} |")
    for r in rows:
        for what, change in r.failures:
            out.append(f"{r.clip}: {what}\n    -> {change}")
        for what, change in r.limits:
            out.append(f"{r.clip} (the robot's limit, not the config's): {what}\n    -> {change}")
        out += [f"{r.clip} (note): {n}" for n in r.notes]
    return "\n".join(out)
