"""Frame-by-frame differential IK on mink, warm-started, with all limits as QP constraints.

One :func:`mink.solve_ik` per frame with ``dt = 1 / fps``: ConfigurationLimit (joint ranges),
VelocityLimit (servo speeds; a step can never exceed limit * dt) and CollisionAvoidanceLimit
(the config's self-collision pairs, plus every robot geom against a floor plane at z = 0) are
passed as ``limits=``. FrameTasks drive the mapped frames, a PostureTask regularises towards
the config's keyframe. While the human foot is in contact the robot's sole frame is pinned:
its target is frozen, flat, on the floor, where the foot was when contact began.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np
from mink.lie import SE3

from humotion.retarget.robots import Robot, collision_geoms
from humotion.retarget.targets import Targets

SOLVER = "daqp"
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


@dataclass
class IkOptions:
    """Solver settings.

    Attributes:
        velocity_limit, collision_limit, floor_limit: turn the limits on/off (benchmarks).
        iterations: solves per frame (1 = one warm-started step per frame).
        first_frame_iterations: solves to converge the first frame from the posture.
        pinned_feet: pin planted feet (else they just track the human foot).
        self_collision_margin: minimum distance kept between the configured geom pairs (m).
    """

    velocity_limit: bool = True
    collision_limit: bool = True
    floor_limit: bool = True
    iterations: int = 1
    first_frame_iterations: int = 60
    pinned_feet: bool = True
    hard_pins: bool = True
    touchdown_height: float = 0.004
    self_collision_margin: float = 0.005
    floor_margin: float = 0.001
    base_linear_speed: float = 2.0
    base_angular_speed: float = 2.0


class FootPinTask(mink.Task):
    """Keep a frame's horizontal position and heading (x, y, yaw) at a target, world frame.

    Used as an equality constraint (``constraints=``) for a planted foot: it cannot slide or
    twist; once it has settled level on the floor its height is held too (``height``), before
    that it settles through the soft FrameTask.
    """

    k = 3

    def __init__(self, model: mujoco.MjModel, frame_name: str, frame_type: str):
        super().__init__(cost=np.ones(3), gain=1.0)
        self.model = model
        self.kind = frame_type
        obj = {"site": mujoco.mjtObj.mjOBJ_SITE, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}
        self.id = mujoco.mj_name2id(model, obj[frame_type], frame_name)
        self.target = np.zeros(3)  # x, y, yaw
        self.height = None  # also hold z at this height (a settled, level foot)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))

    def _pose(self, data):
        if self.kind == "site":
            return data.site_xpos[self.id], data.site_xmat[self.id]
        if self.kind == "body":
            return data.xpos[self.id], data.xmat[self.id]
        return data.geom_xpos[self.id], data.geom_xmat[self.id]

    def current(self, data) -> np.ndarray:
        pos, mat = self._pose(data)
        return np.array([pos[0], pos[1], np.arctan2(mat[3], mat[0])])

    def compute_error(self, configuration) -> np.ndarray:
        e = self.current(configuration.data) - self.target
        e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
        if self.height is not None:
            e = np.append(e, self._pose(configuration.data)[0][2] - self.height)
        return e

    def settled(self, data, height: float, tol: float = 0.0015, tilt: float = 0.1) -> bool:
        """True when the frame sits level within ``tol`` of ``height``."""
        pos, mat = self._pose(data)
        return abs(pos[2] - height) < tol and mat[8] > np.cos(tilt)

    def compute_jacobian(self, configuration) -> np.ndarray:
        d = configuration.data
        if self.kind == "site":
            mujoco.mj_jacSite(self.model, d, self._jacp, self._jacr, self.id)
        elif self.kind == "body":
            mujoco.mj_jacBody(self.model, d, self._jacp, self._jacr, self.id)
        else:
            mujoco.mj_jacGeom(self.model, d, self._jacp, self._jacr, self.id)
        if self.height is not None:
            return np.vstack([self._jacp[:2], self._jacr[2:3], self._jacp[2:3]])
        return np.vstack([self._jacp[:2], self._jacr[2:3]])


class CollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's CollisionAvoidanceLimit with its bound taken as a displacement per solve.

    mink 1.3 bounds the QP variable (a displacement, ``v * dt``) by ``gain * (d - d_min) / dt``,
    which at 30 fps lets geoms close 25x the gap in one step. Evaluating the limit with
    ``dt = 1`` bounds the displacement by ``gain * (d - d_min)``: the gap can never be crossed.
    """

    def compute_qp_inequalities(self, configuration, dt):
        del dt
        return super().compute_qp_inequalities(configuration, 1.0)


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
    feet = {g for f in robot.config.feet for n in f.geoms for g in collision_geoms(model, n)}
    return [g for g in robot_collision_geoms(model) if g not in feet]


class IkSolver:
    """Retargeting IK for one robot; reuse it across clips (model and limits are built once)."""

    def __init__(self, robot: Robot, options: IkOptions | None = None):
        self.robot = robot
        self.options = options or IkOptions()
        self.model = ik_model(robot)
        self.configuration = mink.Configuration(self.model)
        self.posture_q = robot.posture()
        self.posture_task = mink.PostureTask(self.model, cost=robot.config.posture_weight)
        self.posture_task.set_target(self.posture_q)
        self.velocity_limits = robot.velocity_limits()
        self._limits_cache: dict[float, list] = {}
        o = self.options
        self.base_limits = [mink.ConfigurationLimit(self.model)]
        if o.collision_limit and robot.config.collision_pairs:
            self.base_limits.append(CollisionLimit(
                self.model, self_collision_pairs(robot, self.model),
                minimum_distance_from_collisions=o.self_collision_margin,
                collision_detection_distance=robot.config.collision_distance))
        if o.floor_limit:
            self.base_limits.append(CollisionLimit(
                self.model, [(floor_pair_geoms(robot, self.model), [FLOOR_GEOM])],
                minimum_distance_from_collisions=o.floor_margin, collision_detection_distance=0.05))
        self._floor = self.model.geom(FLOOR_GEOM).id
        self._floor_geoms = np.array(robot_collision_geoms(self.model), int)
        self._fromto = np.empty(6)
        self._foot_geoms = {}
        for f in robot.config.feet:
            self._foot_geoms[f.frame] = [g for n in f.geoms for g in collision_geoms(self.model, n)]

    def limits(self, dt: float, with_velocity: bool) -> list:
        if not (with_velocity and self.options.velocity_limit and self.velocity_limits):
            return self.base_limits
        if not hasattr(self, "_velocity_limits"):
            o = self.options
            self._velocity_limits = [
                mink.VelocityLimit(self.model, self.velocity_limits),
                mink.FreeJointVelocityLimit(self.model, max_linear_velocity=o.base_linear_speed,
                                            max_angular_velocity=o.base_angular_speed),
            ]
        return self.base_limits + self._velocity_limits

    def make_tasks(self, targets: Targets) -> list[mink.FrameTask]:
        tasks = []
        for fr in targets.frames:
            tasks.append(mink.FrameTask(fr.name, fr.kind, position_cost=fr.position_weight,
                                        orientation_cost=fr.orientation_weight, lm_damping=0.0))
        return tasks

    def initial_q(self, targets: Targets) -> np.ndarray:
        """The posture keyframe placed at the first root target (position and yaw)."""
        q = self.posture_q.copy()
        root = targets.frames[0].pose[0]
        q[:3] = root[4:]
        w, x, y, z = root[:4]
        yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        q[3:7] = (np.cos(yaw / 2), 0, 0, np.sin(yaw / 2))
        # Keep the feet above the floor: lift the base until the lowest sole is at z >= 0.
        d = mujoco.MjData(self.model)
        d.qpos[:] = q
        mujoco.mj_kinematics(self.model, d)
        low = min(d.site_xpos[:, 2].min() if self.model.nsite else 0.0, 0.0)
        q[2] -= min(low, 0.0)
        return q

    def solve(self, targets: Targets, fps: float) -> tuple[np.ndarray, np.ndarray]:
        """Run the IK over all frames.

        Returns:
            qpos (T, nq) float64, pinned (T, 2) bool (feet pinned by contact).
        """
        o = self.options
        dt = 1.0 / fps
        T = len(targets.contacts)
        tasks = self.make_tasks(targets)
        all_tasks = tasks + [self.posture_task]
        n_feet = 2
        foot_tasks = tasks[-n_feet:]
        foot_frames = targets.frames[-n_feet:]
        swing_cost = [t.cost.copy() for t in foot_tasks]
        pinned_cost = [c * np.array([1, 1, 4, 2, 2, 1]) * 20.0 for c in swing_cost]
        poses = [fr.pose for fr in targets.frames]
        damping = self.robot.config.ik_damping
        conf = self.configuration
        conf.update(self.initial_q(targets))

        qpos = np.empty((T, self.model.nq))
        pinned = np.zeros((T, 2), bool)
        pin_pose = [None, None]
        pins = [FootPinTask(self.model, fr.name, fr.kind) for fr in foot_frames]
        hold = [None, None]
        pinned_soft = [c * np.array([0.0, 0.0, 4.0, 1.0, 1.0, 0.0]) for c in pinned_cost]
        landing_cost = [c * np.array([1.0, 1.0, 2.0, 1.0, 1.0, 1.0]) for c in swing_cost]
        limits_run = self.limits(dt, with_velocity=True)
        for t in range(T):
            for task, pose in zip(tasks, poses):
                task.transform_target_to_world = SE3(pose[t])
            active = []
            for s in range(n_feet if o.pinned_feet else 0):
                task = foot_tasks[s]
                if not targets.contacts[t, s]:
                    pin_pose[s] = hold[s] = None
                    task.cost[:] = swing_cost[s]
                    continue
                if pin_pose[s] is None:
                    pose = self._flat_on_floor(foot_frames[s], t, conf)
                    if t > 0 and self._sole_height(foot_frames[s], conf) > o.touchdown_height:
                        # Still in the air (the robot lags the human): come down level, here.
                        task.transform_target_to_world = pose
                        task.cost[:] = landing_cost[s]
                        continue
                    pin_pose[s] = pose
                pinned[t, s] = True
                task.transform_target_to_world = pin_pose[s]
                if not o.hard_pins:
                    task.cost[:] = pinned_cost[s]
                    continue
                task.cost[:] = pinned_soft[s]
                pins[s].target = self._pin_target(pin_pose[s])
                if hold[s] is None and pins[s].settled(conf.data, o.floor_margin):
                    hold[s] = float(pins[s]._pose(conf.data)[0][2])  # hold it where it settled
                pins[s].height = hold[s]
                active.append(pins[s])
            n_iter = o.first_frame_iterations if t == 0 else o.iterations
            for _ in range(n_iter):
                v = self._solve_pinned(conf, all_tasks, dt, damping, limits_run, active)
                if v is None:
                    # Pins infeasible under the limits (e.g. a leg at full stretch): soft pins.
                    for s in range(n_feet):
                        if pinned[t, s]:
                            foot_tasks[s].cost[:] = pinned_cost[s]
                    v = mink.solve_ik(conf, all_tasks, dt, SOLVER, damping=damping, limits=limits_run)
                conf.integrate_inplace(v, dt)
            if o.floor_limit:
                self._lift_above_floor(conf)
            qpos[t] = conf.q
        return qpos, pinned

    @staticmethod
    def _solve_pinned(conf, tasks, dt, damping, limits, pins):
        """Solve with the pins as equality constraints: first with settled feet's heights held,
        then (if that is infeasible) xy and yaw only. None when both are infeasible."""
        if not pins:
            return mink.solve_ik(conf, tasks, dt, SOLVER, damping=damping, limits=limits)
        try:
            return mink.solve_ik(conf, tasks, dt, SOLVER, damping=damping, limits=limits, constraints=pins)
        except mink.NoSolutionFound:
            pass
        if not any(p.height is not None for p in pins):
            return None
        for p in pins:
            p.height = None
        try:
            return mink.solve_ik(conf, tasks, dt, SOLVER, damping=damping, limits=limits, constraints=pins)
        except mink.NoSolutionFound:
            return None

    def _sole_height(self, frame, conf) -> float:
        """Height (m) of the lowest foot geom above the floor."""
        d = conf.data
        return float(min(mujoco.mj_geomDistance(self.model, d, g, self._floor, 0.2, self._fromto)
                         for g in self._foot_geoms[frame.name]))

    @staticmethod
    def _pin_target(pose: SE3) -> np.ndarray:
        R = pose.rotation().as_matrix()
        p = pose.translation()
        return np.array([p[0], p[1], np.arctan2(R[1, 0], R[0, 0])])

    def _lift_above_floor(self, conf: mink.Configuration) -> None:
        """Raise the base by the depth of any geom below the floor (the linearised floor limit
        can let a tilting box corner dip by a millimetre or two)."""
        m, d = self.model, conf.data
        g = self._floor_geoms
        low = g[d.geom_xpos[g, 2] - m.geom_rbound[g] < 0.0]
        depth = 0.0
        for gid in low:
            depth = min(depth, mujoco.mj_geomDistance(m, d, int(gid), self._floor, 0.01, self._fromto))
        if depth < 0.0:
            q = conf.q.copy()
            q[2] -= depth
            conf.update(q)

    def _flat_on_floor(self, frame, t: int, conf: mink.Configuration) -> SE3:
        """Target for a planted foot: where the robot sole is now (xy), on the floor, level,
        keeping its heading."""
        if frame.kind == "site":
            xpos, xmat = conf.data.site(frame.name).xpos, conf.data.site(frame.name).xmat
        elif frame.kind == "body":
            xpos, xmat = conf.data.body(frame.name).xpos, conf.data.body(frame.name).xmat
        else:
            xpos, xmat = conf.data.geom(frame.name).xpos, conf.data.geom(frame.name).xmat
        R = xmat.reshape(3, 3)
        # Heading of the target's forward axis, level.
        target_R = SE3(frame.pose[t]).rotation().as_matrix()
        fwd_t = target_R[:, 0]
        fwd_now = R[:, 0]
        yaw_now = np.arctan2(fwd_now[1], fwd_now[0])
        yaw_t = np.arctan2(fwd_t[1], fwd_t[0])
        # Level rotation: the target rotation with its tilt removed, turned to the current heading.
        level = _remove_tilt(target_R)
        level = _rot_z(yaw_now - yaw_t) @ level
        pos = np.array([xpos[0], xpos[1], self.options.floor_margin])
        return SE3.from_rotation_and_translation(mink.SO3.from_matrix(level), pos)


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _remove_tilt(R: np.ndarray) -> np.ndarray:
    """R with the rotation that tilts its world-z image away from vertical removed."""
    # Find the column most aligned with world z and rotate it back to vertical.
    k = int(np.argmax(np.abs(R[2])))
    axis = R[:, k] * np.sign(R[2, k])
    v = np.cross(axis, [0, 0, 1.0])
    s, c = np.linalg.norm(v), axis[2]
    if s < 1e-9:
        return R.copy()
    from scipy.spatial.transform import Rotation

    fix = Rotation.from_rotvec(v / s * np.arctan2(s, c)).as_matrix()
    return fix @ R
