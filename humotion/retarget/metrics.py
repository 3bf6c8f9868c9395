"""Quality metrics of a retargeted motion, computed by forward kinematics on the result.

Every retarget reports them (``retarget_metrics.json``): keypoint and hand errors against the
scaled targets (mm), joint-limit and velocity-limit violations (counts; must be 0),
self-collision frames (any two geoms that can collide penetrating: contype/conaffinity
compatible, not on adjacent or welded bodies, not already touching at the rest pose; the IK
avoids only the configured pairs, the metric counts them all) with the worst pairs by name,
foot sliding while in contact (mm/frame),
the share of the human's foot-contact frames in which the robot's foot is held on the floor
(``contact_coverage``), height of the foot's lowest point above the floor in contact frames, the sole
frame's mean height there, and floor penetration (mm), and jitter (mean |joint acceleration|, rad/s^2).

A figure with nothing to measure (no foot ever held, no hand mapped, a single frame) is None
(``null`` in JSON), never 0, and ``not_measured`` says why: ``{metric: reason}``.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field

import mink
import mujoco
import numpy as np

from humotion.retarget.floor import FloorClearance
from humotion.retarget.limits import (
    FLOOR_GEOM,
    SOLE_CORNER,
    robot_collision_geoms,
    self_collision_pairs,
)
from humotion.retarget.robots import Robot
from humotion.retarget.targets import Targets

HAND_JOINTS = ("l_wrist", "r_wrist", "l_hand", "r_hand")
LIMIT_TOL = 1e-6  # rad
VELOCITY_TOL = 1e-6  # relative
REST_CONTACT = 1e-4  # m: geom pairs this close at the rest pose touch by design (not counted)
WORST_PAIRS = 5  # self-colliding pairs named in the metrics


@dataclass
class RetargetMetrics:
    """Quality of one retargeted clip (lengths in mm, angles in rad, time in s).

    A figure is None where there was nothing to measure; ``not_measured`` maps its name to the
    reason. ``self_collision_worst``: the pairs that penetrate, most frames first, each
    ``{"geoms": [a, b], "bodies": [body of a, of b], "frames": n, "depth_mm": deepest}``. ``min_self_distance_mm`` is over
    the configured pairs (what the IK keeps apart)."""

    frames: int
    fps: float
    keypoint_error_mean_mm: float | None
    keypoint_error_max_mm: float | None
    hand_error_mean_mm: float | None
    hand_error_max_mm: float | None
    joint_limit_violations: int
    velocity_limit_violations: int | None
    max_velocity_ratio: float | None
    self_collision_frames: int | None
    min_self_distance_mm: float | None
    contact_frames: int
    contact_coverage: float | None
    contact_height_mean_mm: float | None
    contact_height_max_mm: float | None
    sole_height_mean_mm: float | None
    foot_sliding_mean_mm_per_frame: float | None
    foot_sliding_max_mm_per_frame: float | None
    floor_penetration_mm: float | None
    jitter_rad_s2: float | None
    ik_residual_mean_mm: float | None
    frames_per_second: float = 0.0
    self_collision_worst: list = field(default_factory=list)
    not_measured: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in asdict(self).items()}


def format_metric(figures: dict, key: str, spec: str = ".2f", unit: str = "") -> str:
    """A figure of a metrics dict (``RetargetMetrics.to_dict()``, a validation's ``to_dict()``)
    for a console line: ``"0.35 mm/frame"``, or ``"not measured (no foot held: ...)"``."""
    value = figures.get(key)
    if value is None:
        return f"not measured ({(figures.get('not_measured') or {}).get(key, 'no value')})"
    return f"{format(value, spec)}{' ' + unit if unit else ''}"


def collidable_pairs(model: mujoco.MjModel, geoms, rest_qpos: np.ndarray | None) -> np.ndarray:
    """(P, 2) geom id pairs among ``geoms`` that can collide: contype/conaffinity compatible, on
    bodies that are neither the same rigid piece (welded) nor parent and child, not excluded by
    the MJCF, and not already touching (within REST_CONTACT) at ``rest_qpos`` (nq,; None: no
    pair is left out for touching)."""
    g = np.asarray(sorted({int(x) for x in geoms}), int)
    if len(g) < 2:
        return np.zeros((0, 2), int)
    a, b = np.triu_indices(len(g), 1)
    a, b = g[a], g[b]
    ct, ca = model.geom_contype, model.geom_conaffinity
    ok = ((ct[a] & ca[b]) | (ct[b] & ca[a])) != 0
    weld = model.body_weldid  # each body's rigid piece (the body it is welded to)
    wa, wb = weld[model.geom_bodyid[a]], weld[model.geom_bodyid[b]]
    up = weld[model.body_parentid]  # the rigid piece a body hangs from
    ok &= (wa != wb) & (up[wa] != wb) & (up[wb] != wa)
    if model.nexclude:
        ba, bb = model.geom_bodyid[a], model.geom_bodyid[b]
        sig = set(model.exclude_signature.tolist())
        ok &= ~np.array([(int(x) << 16) + int(y) in sig or (int(y) << 16) + int(x) in sig  # MuJoCo's (body1 << 16) + body2
                         for x, y in zip(ba, bb)], bool)
    pairs = np.stack([a[ok], b[ok]], axis=1)
    if rest_qpos is None:
        return pairs
    d = mujoco.MjData(model)
    d.qpos[:] = rest_qpos
    mujoco.mj_kinematics(model, d)
    fromto = np.empty(6)
    rest = np.array([mujoco.mj_geomDistance(model, d, int(x), int(y), REST_CONTACT, fromto) < REST_CONTACT
                     for x, y in pairs], bool)
    return pairs[~rest] if len(pairs) else pairs


class MetricsEvaluator:
    """Computes :class:`RetargetMetrics`; build once per robot (geom pairs are resolved once).
    Speeds are measured against ``velocity_limits`` (default: the robot's servo speeds)."""

    def __init__(self, robot: Robot, model: mujoco.MjModel, velocity_limits: dict[str, float] | None = None):
        from humotion.retarget.robots import collision_geoms

        self.robot = robot
        ik = model  # the IK model (robot + floor plane); config names resolve on it
        pairs = self_collision_pairs(robot, ik)
        self.self_pairs = np.array(
            mink.CollisionAvoidanceLimit(ik, pairs).geom_id_pairs if pairs else np.zeros((0, 2)), int
        ).reshape(-1, 2)
        self.floor = ik.geom(FLOOR_GEOM).id
        robot_geoms = np.array(robot_collision_geoms(ik), int)
        feet = [[g for n in f.geoms for g in collision_geoms(ik, n)] for f in robot.config.feet]
        body_geoms = [g for g in robot_geoms if not (ik.geom(g).name or "").startswith(SOLE_CORNER)]
        self.all_pairs = collidable_pairs(ik, body_geoms, robot.posture())
        self.collidable = np.zeros((ik.ngeom, ik.ngeom), bool)
        self.collidable[self.all_pairs[:, 0], self.all_pairs[:, 1]] = True
        self.collidable[self.all_pairs[:, 1], self.all_pairs[:, 0]] = True
        # The evaluator's own copy in which only those pairs' geoms collide: mj_collision then
        # skips the floor and the sole corners (half its time). Same kinematics, same geom ids.
        self.model = model = copy.copy(ik)
        idle = np.setdiff1d(np.arange(model.ngeom), self.all_pairs)
        model.geom_contype[idle] = model.geom_conaffinity[idle] = 0
        self.data = mujoco.MjData(model)
        self.robot_floor = FloorClearance(model, robot_geoms, self.floor)
        self.foot_floor = [FloorClearance(model, g, self.floor) for g in feet]
        joints = robot.joint_names
        self.qadr = np.array([model.joint(j).qposadr[0] for j in joints])
        self.ranges = np.array([model.joint(j).range for j in joints])
        self.limited = np.array([bool(model.joint(j).limited[0]) for j in joints])
        vl = robot.velocity_limits() if velocity_limits is None else velocity_limits
        self.vel_limit = np.array([vl.get(j, np.inf) for j in joints])

    def evaluate(self, qpos: np.ndarray, fps: float, targets: Targets, pinned: np.ndarray | None = None):
        """Metrics of ``qpos`` (T, nq) against ``targets``.

        Args:
            pinned: (T, 2) frames where each foot counts as in contact (default: human contacts).
        Returns:
            (RetargetMetrics, ik_residuals (T,) metres).
        """
        m, d = self.model, self.data
        T = len(qpos)
        human = targets.contacts
        contacts = human if pinned is None else pinned
        tracked = [f for f in targets.frames if f.position_weight > 0]
        feet = targets.feet
        # One forward-kinematics pass; everything else works on the stored poses.
        xpos = np.empty((T, m.nbody, 3))
        site_xpos = np.empty((T, m.nsite, 3))
        geom_xpos = np.empty((T, m.ngeom, 3))
        geom_xmat = np.empty((T, m.ngeom, 9))
        hits = []  # (frame, geom a, geom b, depth) of penetrating collidable pairs
        contact_off = m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        m.opt.disableflags &= ~contact_off  # the geometry collides whether or not the model simulates it
        try:
            for t in range(T):
                d.qpos[:] = qpos[t]
                mujoco.mj_kinematics(m, d)
                xpos[t], site_xpos[t] = d.xpos, d.site_xpos
                geom_xpos[t], geom_xmat[t] = d.geom_xpos, d.geom_xmat
                if len(self.all_pairs):
                    hits += self._self_contacts(t)
        finally:
            m.opt.disableflags |= contact_off
        poses = {"body": xpos, "site": site_xpos, "geom": geom_xpos}
        track = _positions(m, tracked, poses)  # (T, K, 3)
        soles = _positions(m, feet, poses)  # (T, 2, 3)
        track_targets = np.stack([f.pose[:, 4:] for f in tracked], axis=1) if tracked else np.zeros((T, 0, 3))
        errors = np.linalg.norm(track - track_targets, axis=2) if tracked else np.zeros((T, 0))

        def restore(t):  # what mj_geomDistance reads, for frame t
            d.geom_xpos[:], d.geom_xmat[:] = geom_xpos[t], geom_xmat[t]

        # Lowest point of each foot above the floor, in contact frames.
        foot_gap = np.zeros((T, 2))
        for s, fc in enumerate(self.foot_floor):
            g = fc.geoms
            z = fc.closed_form(geom_xpos[:, g], geom_xmat[:, g])
            for t in np.flatnonzero(contacts[:, s]) if len(fc.other) else []:
                restore(t)
                z[t, fc.other] = [fc.distance(d, i, 0.5) for i in fc.other]
            foot_gap[:, s] = z.min(axis=1)
        # Floor penetration: the lowest robot geom over the clip.
        rf = self.robot_floor
        z = rf.closed_form(geom_xpos[:, rf.geoms], geom_xmat[:, rf.geoms])
        if len(rf.other):
            low = rf.lower_bound(geom_xpos[:, rf.geoms[rf.other]], rf.other) < 0.005
            for t, k in zip(*np.nonzero(low)):
                restore(t)
                z[t, rf.other[k]] = rf.distance(d, rf.other[k], 0.01)
            z[:, rf.other] = np.where(low, z[:, rf.other], np.inf)
        min_floor = float(np.nanmin(z)) if z.size else np.inf
        min_self = self._min_configured_distance(geom_xpos, restore)
        collide_frames = len({h[0] for h in hits})
        worst = _worst_pairs(m, hits)

        angles = qpos[:, self.qadr]
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        outside = ((angles < lo - LIMIT_TOL) | (angles > hi + LIMIT_TOL)) & self.limited
        missing = {}  # metric -> why it has no value

        def figure(key, value, reason):
            """``value`` if there was something to measure (reason None), else None and why."""
            if reason is None:
                return value
            missing[key] = reason
            return None

        vel_viol = max_ratio = None
        limited = np.isfinite(self.vel_limit)
        speed_reason = ("one frame: no joint speed" if T < 2 else None) or \
            (None if limited.any() else "no joint has a speed limit")
        if speed_reason is None:
            ratio = np.abs(np.diff(angles[:, limited], axis=0)) * fps / self.vel_limit[limited]
            vel_viol, max_ratio = int((ratio > 1.0 + VELOCITY_TOL).sum()), float(ratio.max())
        jitter = float(np.abs(np.diff(angles, n=2, axis=0)).mean() * fps * fps) if T > 2 else None

        hand_cols = [k for k, f in enumerate(tracked) if f.joint in HAND_JOINTS]
        hand = errors[:, hand_cols] if hand_cols else np.zeros((T, 0))
        c_heights = np.abs(foot_gap[contacts])
        sole_heights = np.abs(soles[:, :, 2][contacts])
        slide = np.concatenate([
            np.linalg.norm(np.diff(soles[:, s, :2], axis=0), axis=1)[contacts[1:, s] & contacts[:-1, s]]
            for s in range(2)])
        coverage = float((contacts & human).sum() / human.sum()) if human.any() else None
        coverage_reason = None if human.any() else "the human's feet never touch the floor"
        held_reason = None if contacts.any() else (
            f"no foot held: contact coverage {coverage:.2f}" if coverage is not None else coverage_reason)
        slide_reason = held_reason or (None if slide.size else "no foot held in two frames in a row")
        track_reason = None if errors.size else "no target with a position weight"
        hand_reason = None if hand.size else "no hand target tracked"
        pairs_reason = None if len(self.all_pairs) else "no two geoms can collide"
        configured_reason = None if len(self.self_pairs) else "no collision_pairs configured"
        metrics = RetargetMetrics(
            frames=T,
            fps=float(fps),
            keypoint_error_mean_mm=figure("keypoint_error_mean_mm", _mm(errors.mean()) if errors.size else None, track_reason),
            keypoint_error_max_mm=figure("keypoint_error_max_mm", _mm(errors.max()) if errors.size else None, track_reason),
            hand_error_mean_mm=figure("hand_error_mean_mm", _mm(hand.mean()) if hand.size else None, hand_reason),
            hand_error_max_mm=figure("hand_error_max_mm", _mm(hand.max()) if hand.size else None, hand_reason),
            joint_limit_violations=int(outside.sum()),
            velocity_limit_violations=figure("velocity_limit_violations", vel_viol, speed_reason),
            max_velocity_ratio=figure("max_velocity_ratio", max_ratio, speed_reason),
            self_collision_frames=figure("self_collision_frames", collide_frames, pairs_reason),
            min_self_distance_mm=figure("min_self_distance_mm", _mm(min_self) if np.isfinite(min_self) else None,
                                        configured_reason),
            contact_frames=int(contacts.any(axis=1).sum()),
            contact_coverage=figure("contact_coverage", coverage, coverage_reason),
            contact_height_mean_mm=figure("contact_height_mean_mm", _mm(c_heights.mean()) if c_heights.size else None,
                                          held_reason),
            contact_height_max_mm=figure("contact_height_max_mm", _mm(c_heights.max()) if c_heights.size else None,
                                         held_reason),
            sole_height_mean_mm=figure("sole_height_mean_mm", _mm(sole_heights.mean()) if sole_heights.size else None,
                                       held_reason),
            foot_sliding_mean_mm_per_frame=figure("foot_sliding_mean_mm_per_frame",
                                                  _mm(slide.mean()) if slide.size else None, slide_reason),
            foot_sliding_max_mm_per_frame=figure("foot_sliding_max_mm_per_frame",
                                                 _mm(slide.max()) if slide.size else None, slide_reason),
            floor_penetration_mm=figure("floor_penetration_mm", _mm(max(0.0, -min_floor)) if np.isfinite(min_floor)
                                        else None, None if np.isfinite(min_floor) else "no robot collision geom"),
            jitter_rad_s2=figure("jitter_rad_s2", jitter, None if T > 2 else "under 3 frames: no acceleration"),
            ik_residual_mean_mm=figure("ik_residual_mean_mm", _mm(errors.mean()) if errors.size else None, track_reason),
            self_collision_worst=worst,
            not_measured=missing,
        )
        residuals = errors.mean(axis=1) if errors.size else np.zeros(T)
        return metrics, residuals


    def _self_contacts(self, t: int) -> list[tuple[int, int, int, float]]:
        """(t, geom a, geom b, depth m) for each collidable pair penetrating now (after kinematics)."""
        m, d = self.model, self.data
        mujoco.mj_collision(m, d)
        n = d.ncon
        if not n:
            return []
        geom, dist = d.contact.geom[:n], d.contact.dist[:n]
        hit = self.collidable[geom[:, 0], geom[:, 1]] & (dist < 0.0)
        return [(t, int(a), int(b), float(-x)) for (a, b), x in zip(geom[hit], dist[hit])]

    def _min_configured_distance(self, geom_xpos: np.ndarray, restore) -> float:
        """Smallest distance (m) between the configured (IK-avoided) pairs over the clip: exact
        where the bounding spheres (nearly) touch, their gap (a lower bound) elsewhere; inf
        without pairs. ``restore(t)`` puts frame t's geom poses into the data."""
        m, d = self.model, self.data
        g1, g2 = self.self_pairs[:, 0], self.self_pairs[:, 1]
        if not len(g1):
            return np.inf
        rb = m.geom_rbound
        gap = np.linalg.norm(geom_xpos[:, g1] - geom_xpos[:, g2], axis=2) - (rb[g1] + rb[g2])  # (T, P)
        close = gap < 0.005
        low = float(gap[~close].min()) if (~close).any() else np.inf
        fromto = np.empty(6)
        for t in np.flatnonzero(close.any(axis=1)).tolist():
            restore(t)
            for i in np.flatnonzero(close[t]).tolist():
                low = min(low, mujoco.mj_geomDistance(m, d, int(g1[i]), int(g2[i]), 0.05, fromto))
        return low


def _worst_pairs(model: mujoco.MjModel, hits: list) -> list[dict]:
    """The penetrating pairs of ``hits`` (t, a, b, depth m), most frames first (at most WORST_PAIRS)."""
    per = {}
    for t, a, b, depth in hits:
        frames, deepest = per.get((a, b), (set(), 0.0))
        frames.add(t)
        per[(a, b)] = (frames, max(deepest, depth))
    name = lambda g: model.geom(g).name or f"{model.body(model.geom_bodyid[g]).name}/geom{g}"  # noqa: E731
    rows = sorted(per.items(), key=lambda kv: (-len(kv[1][0]), -kv[1][1]))[:WORST_PAIRS]
    body = lambda g: model.body(model.geom_bodyid[g]).name  # noqa: E731
    return [{"geoms": [name(a), name(b)], "bodies": [body(a), body(b)], "frames": len(f), "depth_mm": round(_mm(x), 3)}
            for (a, b), (f, x) in rows]


def _positions(model: mujoco.MjModel, frames, poses: dict) -> np.ndarray:
    """(T, len(frames), 3) world positions of named sites / bodies / geoms, from stored poses
    ``{"site": (T, nsite, 3), "body": (T, nbody, 3), "geom": (T, ngeom, 3)}``."""
    obj = {"site": mujoco.mjtObj.mjOBJ_SITE, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}
    T = len(poses["body"])
    out = np.empty((T, len(frames), 3))
    for k, f in enumerate(frames):
        out[:, k] = poses[f.kind][:, mujoco.mj_name2id(model, obj[f.kind], f.name)]
    return out


def _mm(x) -> float:
    return float(x) * 1000.0
