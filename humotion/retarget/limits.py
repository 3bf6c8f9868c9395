"""QP limits the retarget IK adds to mink's: one collision limit for self and floor pairs.

:class:`CollisionLimit` is mink's CollisionAvoidanceLimit evaluated as a bound on the
per-solve displacement, with per-group margins; :func:`ik_model` is the robot with a floor plane
and tiny spheres at its sole corners, so the floor limit sees every corner of a tilting foot.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink import Constraint

from humotion.geometry import geom_points
from humotion.retarget import mink_compat
from humotion.retarget.jacobians import PointJacobians
from humotion.retarget.robots import Robot, collision_geoms

FLOOR_GEOM = "humotion_ik_floor"
SOLE_CORNER = "humotion_sole_"
SUPPORT_POINT = "humotion_support_"
# A foot point this close to its lowest bears weight (the check counts 12 mm: the IK's polygon
# is never larger than the check's).
SOLE_FACE_M = 0.005


def ik_model(robot: Robot) -> mujoco.MjModel:
    """The robot with a floor plane added (for the floor limit); same qpos layout."""
    spec = robot.spec()
    _add_sole_corners(spec, robot)
    spec.worldbody.add_geom(name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            contype=3, conaffinity=3)
    return spec.compile()


def _add_sole_corners(spec: mujoco.MjSpec, robot: Robot) -> None:
    """Four tiny spheres at the lower corners of each foot's bounding box (IK model only), and
    four (colliding with nothing) at the corners of the part of the sole that bears weight, which
    outline the support polygon (:class:`humotion.retarget.balance.SupportLimit`).

    The floor limit then sees every corner of a tilting sole, not only the currently lowest
    point; the sole face is the convex hull of its corners, so corners above the floor keep the
    whole sole above it. "Lower" is the floor's side of each foot body in the standing
    reference pose (:func:`sole_up`), not the body's own -z: a y-up model with identity body
    frames has its body z forward, and corners across it lay on the foot's back face."""
    model = robot.model
    data = mujoco.MjData(model)
    data.qpos[:] = robot.reference_qpos
    mujoco.mj_kinematics(model, data)
    bodies = {b.name: b for b in spec.bodies}
    for foot in robot.config.feet:
        geoms = [g for n in foot.geoms for g in collision_geoms(model, n)]
        by_body: dict[int, list[int]] = {}
        for g in geoms:
            by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
        for bid, gs in by_body.items():
            body = bodies[model.body(bid).name]
            up = sole_up(data, bid, np.array([0.0, 0.0, 1.0]))
            _add_corner_spheres(body, f"{SOLE_CORNER}{foot.side}_{bid}", body_sole_corners(model, gs, up), collides=True)
            _add_corner_spheres(body, f"{SUPPORT_POINT}{foot.side}_{bid}", _bearing_corners(model, gs, up),
                                collides=False)


def sole_up(data: mujoco.MjData, body: int, up) -> np.ndarray:
    """(3,) world ``up`` (3,) in ``body``'s frame, pose of ``data`` (kinematics done): the normal
    of the sole face when that pose stands the foot flat."""
    return data.xmat[body].reshape(3, 3).T @ np.asarray(up, float)


def _sole_axes(up: np.ndarray) -> np.ndarray:
    """(3, 3) columns u, v, n: ``up`` (3,, body frame) as n and two axes across it, the body
    axes nearest the sole plane (so a level body frame gives its own x, y, z)."""
    n = up / np.linalg.norm(up)
    k = int(np.argmax(np.abs(n)))
    u = np.eye(3)[(k + 1) % 3]
    u = u - (u @ n) * n
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(n, u), n], axis=1)


def _box_corners(points: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(4, 3) body-frame corners of the bottom face of the box around ``points`` (P, 3) whose
    faces lie across and along ``up`` (3,)."""
    axes = _sole_axes(up)
    c = points @ axes
    lo, hi = c.min(axis=0), c.max(axis=0)
    return np.array([[x, y, lo[2]] for x, y in ((lo[0], lo[1]), (lo[0], hi[1]), (hi[0], lo[1]), (hi[0], hi[1]))]) @ axes.T


def body_sole_corners(model: mujoco.MjModel, geoms: list[int], up) -> np.ndarray:
    """(4, 3) the IK's sole corners of ``geoms`` (one body's) in that body's frame: the bottom
    corners of the box around the geoms, its bottom face across ``up`` (3,, body frame:
    :func:`sole_up`). The box holds the geoms' own surface (a capsule's or sphere's by its
    radius, :func:`geom_body_points`), not their bounding boxes: a capsule pitched in its body
    reached 0.4 r lower in its turned bounding box than it does, and its foot never read as down."""
    n = np.asarray(up, float) / np.linalg.norm(up)
    axes = _sole_axes(n)
    pts = []
    for g in geoms:
        p, r = geom_body_points(model, g)
        pts += [p + s * r * axes[:, k] for k in range(3) for s in (-1, 1)]
    return _box_corners(np.concatenate(pts), n)


def geom_body_points(model: mujoco.MjModel, g: int) -> tuple[np.ndarray, float]:
    """(P, 3) :func:`humotion.geometry.geom_points` of geom ``g`` in its body's frame, and the
    radius around them."""
    local, r = geom_points(model, g)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.geom_quat[g])
    return model.geom_pos[g] + local @ R.reshape(3, 3).T, r


def _add_corner_spheres(body, name: str, corners: np.ndarray, collides: bool) -> None:
    """Four tiny massless spheres ``name_0..3`` at ``corners`` (4, 3) (body frame); ``collides``:
    seen by the floor limit (contype 2), else by nothing."""
    kind = 2 if collides else 0
    for k, pos in enumerate(corners):
        body.add_geom(name=f"{name}_{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[1e-4, 0, 0],
                      pos=pos, contype=kind, conaffinity=kind, mass=0, group=5)


def _bearing_corners(model: mujoco.MjModel, geoms: list[int], up: np.ndarray) -> np.ndarray:
    """(4, 3) corners (body frame) of the box around the points of ``geoms`` that bear weight on
    a floor across ``up`` (3,, body frame) below them: those within :data:`SOLE_FACE_M` of the
    lowest, as the check finds its support polygon (:func:`humotion.geometry.geom_points`: a
    sphere-footed sole stands on the spheres' lowest points, not on their bounding box)."""
    n = up / np.linalg.norm(up)
    pts = []
    for g in geoms:
        p, r = geom_body_points(model, g)
        pts.append(p - r * n)
    pts = np.concatenate(pts)
    h = pts @ n
    return _box_corners(pts[h <= h.min() + SOLE_FACE_M], n)


class CollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's CollisionAvoidanceLimit (its private broadphase through
    :mod:`humotion.retarget.mink_compat`) with its bound taken as a displacement per solve, per-group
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
        rest: (nq,) the robot's rest pose: a pair closer than twice its margin there keeps half
            its rest clearance instead (an upper arm 22 mm from the torso at rest, under a 20 mm
            margin, could not swing in for a clap).
    """

    def __init__(self, model: mujoco.MjModel, groups, rest: np.ndarray | None = None):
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
        self.relaxed = False  # True: a pair inside its margin need not separate, only not close in
        self._pair_array = np.array(pairs, int).reshape(-1, 2)
        self.geom_id_pairs = pairs
        self.max_num_contacts = len(pairs)
        self.pair_min_distance = np.array(min_dist, float)
        if rest is not None:
            self.pair_min_distance = np.minimum(self.pair_min_distance, 0.5 * _clearances(model, rest, pairs))
        self.pair_detection = np.array(detect)
        self._bp = bp = mink_compat.broadphase(self, model)
        self._ss_bound2 = (bp.ss_rsum + self.pair_detection[bp.ss_idx]) ** 2
        self._pg_bound = bp.pg_rother + self.pair_detection[bp.pg_idx]
        self._detect_list = self.pair_detection.tolist()

        planes = np.unique(bp.pg_plane)
        self._static_plane = None
        if len(planes) == 1 and model.body_weldid[model.geom_bodyid[planes[0]]] == 0:
            d = mujoco.MjData(model)
            mujoco.mj_kinematics(model, d)
            self._static_plane = (d.geom_xpos[planes[0]].copy(), d.geom_xmat[planes[0]][[2, 5, 8]].copy())
        self._fromto_all = np.zeros((len(pairs), 6))
        self._dist_all = np.zeros(len(pairs))
        self._pair_bodies = model.geom_bodyid[self._pair_array]
        self._point_jacobians = PointJacobians(model)
        self._cached = (None, None, ())  # (pose key, rows, active pairs) of the last evaluation

    def pairs_with(self, geoms) -> np.ndarray:
        """(n_pairs,) bool mask of the pairs involving any of ``geoms`` (for :attr:`skip`)."""
        return np.isin(self._pair_array, list(geoms)).any(axis=1)

    @staticmethod
    def _pairs_of(model, geom_pairs) -> list[tuple[int, int]]:
        return mink_compat.geom_id_pairs(model, geom_pairs)

    def _fallback_normal(self, data: mujoco.MjData, idx: int) -> np.ndarray:
        """Direction from geom 1 to geom 2 of a pair that touches exactly: a plane's normal
        (towards the other geom), else the line between the geom centres."""
        g1, g2 = self.geom_id_pairs[idx]
        plane = mujoco.mjtGeom.mjGEOM_PLANE
        if self.model.geom_type[g1] == plane:
            return data.geom_xmat[g1][[2, 5, 8]].copy()
        if self.model.geom_type[g2] == plane:
            return -data.geom_xmat[g2][[2, 5, 8]]
        v = data.geom_xpos[g2] - data.geom_xpos[g1]
        return v / max(np.linalg.norm(v), 1e-12)

    def _survivors(self, data: mujoco.MjData) -> np.ndarray:
        """Pairs not in :attr:`skip` whose bounding spheres (or, against a plane, the geom's
        bounding sphere) come within the pair's own detection distance."""
        xpos, bp = data.geom_xpos, self._bp
        diff = xpos[bp.ss_g1] - xpos[bp.ss_g2]
        near = bp.ss_idx[(diff * diff).sum(axis=1) <= self._ss_bound2]
        if self._static_plane is not None:  # one plane fixed to the world (the IK floor)
            point, up = self._static_plane
            signed = (xpos[bp.pg_other] - point) @ up
        else:
            up = data.geom_xmat[bp.pg_plane][:, [2, 5, 8]]
            signed = np.einsum("ij,ij->i", up, xpos[bp.pg_other] - xpos[bp.pg_plane])
        out = np.concatenate([bp.keep_idx, near, bp.pg_idx[signed <= self._pg_bound]])
        return out[~self.skip[out]]

    def compute_qp_inequalities(self, configuration, dt):
        # The rows depend on the pose (and skip / relaxed), not on dt: a frame re-solved in
        # sub-steps from the pose its whole-frame solve started at gets them again unchanged.
        del dt
        key = (configuration.q.tobytes(), self.relaxed, self.skip.tobytes())
        if key == self._cached[0]:
            self.last_active = list(self._cached[2])
            return self._cached[1]
        out = self._rows(configuration)
        self._cached = (key, out, tuple(self.last_active))
        return out

    def _rows(self, configuration) -> Constraint:
        model, data = self.model, configuration.data
        indices = self._survivors(data) if self.max_num_contacts else []
        ft, dist = self._fromto_all, self._dist_all
        active = []
        pairs, detect, distance = self.geom_id_pairs, self._detect_list, mujoco.mj_geomDistance
        for idx in indices.tolist() if len(indices) else []:
            g1, g2 = pairs[idx]
            d = distance(model, data, g1, g2, detect[idx], ft[idx])
            if d < detect[idx] - 1e-12:
                dist[idx] = d
                active.append(idx)
        self.last_active = active
        if not active:
            return Constraint()
        act = np.array(active)
        d = dist[act]
        fa = ft[act]
        # Contact normal from geom 1 to geom 2; the from-to vector flips inside a penetration.
        n = fa[:, 3:] - fa[:, :3]
        norm = np.sqrt((n * n).sum(axis=1))
        touching = norm <= 1e-12
        n *= (np.where(d >= 0, 1.0, -1.0) / np.where(touching, 1.0, norm))[:, None]
        if touching.any():  # touching exactly: no from-to direction
            for k in np.flatnonzero(touching):
                n[k] = self._fallback_normal(data, act[k])
        # Separation rate n . (J2 - J1) dq at the witness points; the row bounds its decrease.
        bodies = self._pair_bodies[act]
        rows = self._point_jacobians.along(data, np.concatenate([bodies[:, 0], bodies[:, 1]]),
                                           np.concatenate([fa[:, :3], fa[:, 3:]]), np.concatenate([n, -n]))
        G = rows[: len(act)] + rows[len(act):]
        h = self.pair_gain[act] * (d - self.pair_min_distance[act])
        if self.relaxed:
            h = np.maximum(h, 0.0)
        return Constraint(G=G, h=h)


class JointBoxLimit(mink.ConfigurationLimit):
    """mink's ConfigurationLimit, VelocityLimit and FreeJointVelocityLimit as one set of rows,
    with optional joint acceleration limits.

    Each of the three bounds the per-step displacement of a dof from above and below; for a
    dof bounded by both its range and its speed only the tighter bound can be active, so this
    limit emits one upper and one lower row per dof, ``max(-gain * (q - lower), -v_max * dt)
    <= dq <= min(gain * (upper - q), v_max * dt)``, plus the free joint's body-frame linear
    rows. The feasible set is the intersection of the three limits' (identical QP solutions),
    with half the rows for the QP solver.

    With ``accelerations`` and :attr:`previous` (the last step's displacement) set, each
    accelerated dof's displacement also stays within ``a_max * dt^2`` of the previous one (a
    servo reverses only as fast as its torque can turn its rotor); where that would leave the
    range and speed box, the range and speed win.

    Args:
        model: MuJoCo model (hinge and slide joints, one free joint; a limited ball joint keeps
            mink's angle row).
        velocities: {joint name: max speed (rad/s or m/s)}; joints not named have no speed limit.
        base_linear, base_angular: free joint speed limits (m/s, rad/s, body frame), or None.
        gain, min_distance_from_limits: as for :class:`mink.ConfigurationLimit`.
        accelerations: {joint name: max acceleration (rad/s^2)}.
    """

    def __init__(self, model: mujoco.MjModel, velocities: dict[str, float] | None = None,
                 base_linear: float | None = None, base_angular: float | None = None,
                 gain: float = 0.95, min_distance_from_limits: float = 0.0,
                 accelerations: dict[str, float] | None = None):
        super().__init__(model, gain=gain, min_distance_from_limits=min_distance_from_limits)
        nv = model.nv
        vmax = np.full(nv, np.inf)
        qadr = np.full(nv, -1)
        for j in range(model.njnt):
            if int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                qadr[model.jnt_dofadr[j]] = model.jnt_qposadr[j]
        amax = np.full(nv, np.inf)
        for limits, out in ((velocities, vmax), (accelerations, amax)):
            for name, v in (limits or {}).items():
                out[model.jnt_dofadr[model.joint(name).id]] = v
        self._lin_dofs = None
        free = [j for j in range(model.njnt) if int(model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_FREE)]
        if free and base_angular is not None:
            vmax[model.jnt_dofadr[free[0]] + 3:model.jnt_dofadr[free[0]] + 6] = base_angular
        if free and base_linear is not None:
            self._lin_dofs = model.jnt_dofadr[free[0]] + np.arange(3)
            self._base_body = int(model.jnt_bodyid[free[0]])
            self.base_linear = float(base_linear)
        ranged = np.zeros(nv, bool)
        if len(self.indices):
            ranged[self.indices] = True
        self._dofs = np.flatnonzero(ranged | np.isfinite(vmax) | np.isfinite(amax))
        self._vmax = vmax[self._dofs]
        self._amax = amax[self._dofs]
        self._accelerated = np.isfinite(self._amax)
        self.accelerates = bool(self._accelerated.any())  # any dof has an acceleration bound
        self.previous = None  # (nv,) the last frame's displacement: the acceleration bounds follow it
        self._ranged = ranged[self._dofs]
        self._qadr = qadr[self._dofs][self._ranged]
        n = len(self._dofs)
        n_lin = 0 if self._lin_dofs is None else 3
        self._ball_rows = len(mink_compat.ball_qposadr(self))
        self._G = np.zeros((2 * (n + n_lin), nv))
        self._G[np.arange(n), self._dofs] = 1.0
        self._G[n + np.arange(n), self._dofs] = -1.0
        self._h = np.empty(2 * (n + n_lin))
        self._n = n

    def compute_qp_inequalities(self, configuration, dt):
        q = configuration.q
        n, h = self._n, self._h
        step = self._vmax * dt
        upper, lower = step.copy(), step.copy()
        qa = self._qadr
        r = self._ranged
        upper[r] = np.minimum(step[r], self.gain * (self.upper[qa] - q[qa]))
        lower[r] = np.minimum(step[r], self.gain * (q[qa] - self.lower[qa]))
        if self.accelerates:
            # Brake before a range end: a step s leaves room to stop, s + (s - d) + (s - 2 d) + ...
            # within the distance left, d = a_max dt^2 per step.
            acc = self._accelerated & r
            qa_acc = self._qadr[acc[r]]
            d = self._amax[acc] * dt * dt
            for bound, room in ((upper, self.upper[qa_acc] - q[qa_acc]), (lower, q[qa_acc] - self.lower[qa_acc])):
                bound[acc] = np.minimum(bound[acc], d * (np.sqrt(0.25 + 2.0 * np.maximum(self.gain * room, 0.0) / d) - 0.5))
        if self.previous is not None and self.accelerates:
            # |dq - previous| <= a_max dt^2, unless that leaves the range / speed box (the range wins).
            prev = self.previous[self._dofs]
            change = self._amax * dt * dt
            up = np.minimum(upper, prev + change)
            low = np.minimum(lower, change - prev)
            ok = up + low >= 0.0
            upper = np.where(ok, up, upper)
            lower = np.where(ok, low, lower)
        h[:n] = upper
        h[n:2 * n] = lower
        if self._lin_dofs is not None:
            R = configuration.data.xmat[self._base_body].reshape(3, 3)
            self._G[2 * n:2 * n + 3, self._lin_dofs] = R.T
            self._G[2 * n + 3:, self._lin_dofs] = -R.T
            h[2 * n:] = self.base_linear * dt
        if self._ball_rows:  # a limited ball joint's angle: mink's own rows, appended last
            rows = self._ball_rows
            ball = super().compute_qp_inequalities(configuration, dt)
            return Constraint(G=np.vstack([self._G, ball.G[-rows:]]), h=np.concatenate([h, ball.h[-rows:]]))
        return Constraint(G=self._G, h=h)


def _clearances(model: mujoco.MjModel, qpos: np.ndarray, pairs, far: float = 1.0) -> np.ndarray:
    """(P,) distance (m) between the geoms of each pair at ``qpos``, capped at ``far``; 0 where they touch."""
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(model, d)
    return np.array([max(mujoco.mj_geomDistance(model, d, a, b, far, None), 0.0) for a, b in pairs])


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
