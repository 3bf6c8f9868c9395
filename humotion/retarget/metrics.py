"""Quality metrics of a retargeted motion, computed by forward kinematics on the result.

Every retarget reports them (``retarget_metrics.json``): keypoint and hand errors against the
scaled targets (mm), joint-limit and velocity-limit violations (counts; must be 0),
self-collision frames (configured pairs penetrating), foot sliding while in contact (mm/frame),
the share of the human's foot-contact frames in which the robot's foot is held on the floor
(``contact_coverage``), height of the foot's lowest point above the floor in contact frames, the sole
frame's mean height there, and floor penetration (mm), and jitter (mean |joint acceleration|, rad/s^2).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mink
import mujoco
import numpy as np

from humotion.retarget.floor import FloorClearance
from humotion.retarget.limits import (
    FLOOR_GEOM,
    robot_collision_geoms,
    self_collision_pairs,
)
from humotion.retarget.robots import Robot
from humotion.retarget.targets import Targets

HAND_JOINTS = ("l_wrist", "r_wrist", "l_hand", "r_hand")
LIMIT_TOL = 1e-6  # rad
VELOCITY_TOL = 1e-6  # relative


@dataclass
class RetargetMetrics:
    """Quality of one retargeted clip (lengths in mm, angles in rad, time in s)."""

    frames: int
    fps: float
    keypoint_error_mean_mm: float
    keypoint_error_max_mm: float
    hand_error_mean_mm: float
    hand_error_max_mm: float
    joint_limit_violations: int
    velocity_limit_violations: int
    max_velocity_ratio: float
    self_collision_frames: int
    min_self_distance_mm: float
    contact_frames: int
    contact_coverage: float
    contact_height_mean_mm: float
    contact_height_max_mm: float
    sole_height_mean_mm: float
    foot_sliding_mean_mm_per_frame: float
    foot_sliding_max_mm_per_frame: float
    floor_penetration_mm: float
    jitter_rad_s2: float
    ik_residual_mean_mm: float
    frames_per_second: float = 0.0

    def to_dict(self) -> dict:
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in asdict(self).items()}


class MetricsEvaluator:
    """Computes :class:`RetargetMetrics`; build once per robot (geom pairs are resolved once).
    Speeds are measured against ``velocity_limits`` (default: the robot's servo speeds)."""

    def __init__(self, robot: Robot, model: mujoco.MjModel, velocity_limits: dict[str, float] | None = None):
        from humotion.retarget.robots import collision_geoms

        self.robot = robot
        self.model = model  # the IK model (robot + floor plane)
        self.data = mujoco.MjData(model)
        pairs = self_collision_pairs(robot, model)
        self.self_pairs = np.array(
            mink.CollisionAvoidanceLimit(model, pairs).geom_id_pairs if pairs else np.zeros((0, 2)), int
        ).reshape(-1, 2)
        self.floor = model.geom(FLOOR_GEOM).id
        robot_geoms = np.array(robot_collision_geoms(model), int)
        self.robot_floor = FloorClearance(model, robot_geoms, self.floor)
        self.foot_floor = [FloorClearance(model, [g for n in f.geoms for g in collision_geoms(model, n)], self.floor)
                           for f in robot.config.feet]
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
        for t in range(T):
            d.qpos[:] = qpos[t]
            mujoco.mj_kinematics(m, d)
            xpos[t], site_xpos[t] = d.xpos, d.site_xpos
            geom_xpos[t], geom_xmat[t] = d.geom_xpos, d.geom_xmat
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
        # Self-collision: exact distances only where the bounding spheres (nearly) touch.
        min_self, collide_frames = np.inf, 0
        g1, g2 = self.self_pairs[:, 0], self.self_pairs[:, 1]
        if len(g1):
            rb = m.geom_rbound
            gap = np.linalg.norm(geom_xpos[:, g1] - geom_xpos[:, g2], axis=2) - (rb[g1] + rb[g2])  # (T, P)
            close = gap < 0.005
            if (~close).any():
                min_self = float(gap[~close].min())  # a lower bound for the pairs not computed
            fromto = np.empty(6)
            pairs = list(zip(g1.tolist(), g2.tolist()))
            dist = np.full(close.shape, np.inf)
            distance = mujoco.mj_geomDistance
            for t in np.flatnonzero(close.any(axis=1)).tolist():
                restore(t)
                rows = np.flatnonzero(close[t])
                dist[t, rows] = [distance(m, d, pairs[i][0], pairs[i][1], 0.05, fromto) for i in rows.tolist()]
            if close.any():
                min_self = min(min_self, float(dist[close].min()))
            collide_frames = int((dist < 0.0).any(axis=1).sum())

        angles = qpos[:, self.qadr]
        lo, hi = self.ranges[:, 0], self.ranges[:, 1]
        outside = ((angles < lo - LIMIT_TOL) | (angles > hi + LIMIT_TOL)) & self.limited
        if T > 1:
            speed = np.abs(np.diff(angles, axis=0)) * fps
            ratio = speed / self.vel_limit
            vel_viol = int((ratio > 1.0 + VELOCITY_TOL).sum())
            max_ratio = float(ratio.max()) if np.isfinite(ratio).any() else 0.0
        else:
            vel_viol, max_ratio = 0, 0.0
        jitter = float(np.abs(np.diff(angles, n=2, axis=0)).mean() * fps * fps) if T > 2 else 0.0

        hand_cols = [k for k, f in enumerate(tracked) if f.joint in HAND_JOINTS]
        hand = errors[:, hand_cols] if hand_cols else np.zeros((T, 0))
        c_heights = np.abs(foot_gap[contacts]) if contacts.any() else np.zeros(0)
        sole_heights = np.abs(soles[:, :, 2][contacts]) if contacts.any() else np.zeros(0)
        slide = []
        for s in range(2):
            both = contacts[1:, s] & contacts[:-1, s]
            step = np.linalg.norm(np.diff(soles[:, s, :2], axis=0), axis=1)
            slide.append(step[both])
        slide = np.concatenate(slide)
        metrics = RetargetMetrics(
            frames=T,
            fps=float(fps),
            keypoint_error_mean_mm=_mm(errors.mean()) if errors.size else 0.0,
            keypoint_error_max_mm=_mm(errors.max()) if errors.size else 0.0,
            hand_error_mean_mm=_mm(hand.mean()) if hand.size else 0.0,
            hand_error_max_mm=_mm(hand.max()) if hand.size else 0.0,
            joint_limit_violations=int(outside.sum()),
            velocity_limit_violations=vel_viol,
            max_velocity_ratio=max_ratio,
            self_collision_frames=collide_frames,
            min_self_distance_mm=_mm(min_self) if np.isfinite(min_self) else 1000.0,
            contact_frames=int(contacts.any(axis=1).sum()),
            contact_coverage=float((contacts & human).sum() / human.sum()) if human.any() else 1.0,
            contact_height_mean_mm=_mm(c_heights.mean()) if c_heights.size else 0.0,
            contact_height_max_mm=_mm(c_heights.max()) if c_heights.size else 0.0,
            sole_height_mean_mm=_mm(sole_heights.mean()) if sole_heights.size else 0.0,
            foot_sliding_mean_mm_per_frame=_mm(slide.mean()) if slide.size else 0.0,
            foot_sliding_max_mm_per_frame=_mm(slide.max()) if slide.size else 0.0,
            floor_penetration_mm=_mm(max(0.0, -min_floor)) if np.isfinite(min_floor) else 0.0,
            jitter_rad_s2=jitter,
            ik_residual_mean_mm=_mm(errors.mean()) if errors.size else 0.0,
        )
        residuals = errors.mean(axis=1) if errors.size else np.zeros(T)
        return metrics, residuals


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
