"""QP limits the retarget IK adds to mink's: one collision limit for self and floor pairs.

:class:`CollisionLimit` is mink's CollisionAvoidanceLimit evaluated as a bound on the
per-solve displacement, with per-group margins; :func:`ik_model` is the robot with a floor plane
and tiny spheres at its sole corners, so the floor limit sees every corner of a tilting foot.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian
from mink.limits.limit import Constraint

from humotion.retarget.robots import Robot, collision_geoms

FLOOR_GEOM = "humotion_ik_floor"
SOLE_CORNER = "humotion_sole_"


def ik_model(robot: Robot) -> mujoco.MjModel:
    """The robot with a floor plane added (for the floor limit); same qpos layout."""
    spec = robot.spec()
    _add_sole_corners(spec, robot)
    spec.worldbody.add_geom(name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            contype=3, conaffinity=3)
    return spec.compile()


def _add_sole_corners(spec: mujoco.MjSpec, robot: Robot) -> None:
    """Four tiny spheres at the lower corners of each foot's bounding box (IK model only).

    The floor limit then sees every corner of a tilting sole, not only the currently lowest
    point; the sole face is the convex hull of its corners, so corners above the floor keep the
    whole sole above it."""
    model = robot.model
    bodies = {b.name: b for b in spec.bodies}
    for foot in robot.config.feet:
        geoms = [g for n in foot.geoms for g in collision_geoms(model, n)]
        by_body: dict[int, list[int]] = {}
        for g in geoms:
            by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
        for bid, gs in by_body.items():
            lo, hi = _body_frame_aabb(model, gs)
            body = bodies[model.body(bid).name]
            for k, (x, y) in enumerate(((lo[0], lo[1]), (lo[0], hi[1]), (hi[0], lo[1]), (hi[0], hi[1]))):
                body.add_geom(name=f"{SOLE_CORNER}{foot.side}_{bid}_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                              size=[1e-4, 0, 0], pos=[x, y, lo[2]], contype=2, conaffinity=2, mass=0, group=5)


def _body_frame_aabb(model: mujoco.MjModel, geoms: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box (in the geoms' body frame) around the given geoms."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in geoms:
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        R = R.reshape(3, 3)
        half = model.geom_aabb[g, 3:]
        centre = model.geom_pos[g] + R @ model.geom_aabb[g, :3]
        extent = np.abs(R) @ half
        lo = np.minimum(lo, centre - extent)
        hi = np.maximum(hi, centre + extent)
    return lo, hi


class CollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's CollisionAvoidanceLimit with its bound taken as a displacement per solve, per-group
    margins, and only the rows of pairs within their detection distance.

    mink 1.3 bounds the QP variable (a displacement, ``v * dt``) by ``gain * (d - d_min) / dt``,
    which at 30 fps lets geoms close 25x the gap in one step. Here the displacement along the
    contact normal is bounded by ``gain * (d - d_min)``: the gap cannot be crossed (to first
    order), and a pair that ends up inside the margin is pushed back out. Pairs farther than
    their detection distance contribute no row (mink adds an unbounded one).

    Args:
        model: MuJoCo model.
        groups: ``(geom_pairs, minimum_distance, detection_distance, gain)`` per group, e.g. the
            self-collision pairs and the robot-vs-floor pairs, so one limit serves both; gain is
            the fraction of the gap (beyond the margin) one solve may close.
    """

    def __init__(self, model: mujoco.MjModel, groups):
        pairs, min_dist, detect, gains = [], [], [], []
        for geom_pairs, minimum, detection, gain in groups:
            ids = self._pairs_of(model, geom_pairs)
            pairs += ids
            min_dist += [minimum] * len(ids)
            detect += [detection] * len(ids)
            gains += [gain] * len(ids)
        super().__init__(model, [], collision_detection_distance=max(detect, default=0.01))
        self.pair_gain = np.array(gains)
        self.last_active: list[int] = []  # pairs that got a row in the last evaluation
        self.skip = np.zeros(len(pairs), bool)  # pairs left out of the next evaluations
        self._pair_array = np.array(pairs, int).reshape(-1, 2)
        self.geom_id_pairs = pairs
        self.max_num_contacts = len(pairs)
        self.pair_min_distance = np.array(min_dist)
        self.pair_detection = np.array(detect)
        self._init_broadphase(model)

    def pairs_with(self, geoms) -> np.ndarray:
        """(n_pairs,) bool mask of the pairs involving any of ``geoms`` (for :attr:`skip`)."""
        return np.isin(self._pair_array, list(geoms)).any(axis=1)

    @staticmethod
    def _pairs_of(model, geom_pairs) -> list[tuple[int, int]]:
        probe = mink.CollisionAvoidanceLimit(model, geom_pairs, broadphase=False)
        return sorted(probe.geom_id_pairs)

    def compute_qp_inequalities(self, configuration, dt):
        del dt
        model, data = self.model, configuration.data
        indices = self._broadphase_survivors(data) if self.max_num_contacts else []
        rows, bounds = [], []
        self.last_active = []
        skip = self.skip
        for idx in indices:
            if skip[idx]:
                continue
            g1, g2 = self.geom_id_pairs[idx]
            distmax = self.pair_detection[idx]
            dist = mujoco.mj_geomDistance(model, data, g1, g2, distmax, self._fromto)
            if dist >= distmax - 1e-12:
                continue
            row = compute_contact_normal_jacobian(
                model, data, g1, g2, self._fromto, self._normal, self._jac1, self._jac2)
            # Inside the margin the bound turns negative: the pair must move apart again.
            bounds.append(self.pair_gain[idx] * (dist - self.pair_min_distance[idx]))
            self.last_active.append(idx)
            rows.append(-row if dist >= 0 else row)
        if not rows:
            return Constraint()
        return Constraint(G=np.array(rows), h=np.array(bounds))


def self_collision_pairs(robot: Robot, model: mujoco.MjModel) -> list[tuple[list[int], list[int]]]:
    """The config's collision pairs as geom id groups of ``model``."""
    out = []
    for a, b in robot.config.collision_pairs:
        ga = [g for n in a for g in collision_geoms(model, n)]
        gb = [g for n in b for g in collision_geoms(model, n)]
        out.append((ga, gb))
    return out


def robot_collision_geoms(model: mujoco.MjModel) -> list[int]:
    floor = model.geom(FLOOR_GEOM).id
    return [g for g in range(model.ngeom)
            if g != floor and (model.geom_contype[g] or model.geom_conaffinity[g]) and model.geom_bodyid[g] != 0]


def floor_pair_geoms(robot: Robot, model: mujoco.MjModel) -> list[int]:
    """Geoms the floor limit watches: the sole corners and every non-foot collision geom."""
    feet = {g for f in robot.config.feet for n in f.geoms for g in collision_geoms(model, n)
            if not (model.geom(g).name or "").startswith(SOLE_CORNER)}  # a body name also covers its corners
    return [g for g in robot_collision_geoms(model) if g not in feet]
