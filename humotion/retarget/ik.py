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


def ik_model(robot: Robot) -> mujoco.MjModel:
    """The robot with a floor plane added (for the floor limit); same qpos layout."""
    spec = robot.spec()
    spec.worldbody.add_geom(name=FLOOR_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            contype=1, conaffinity=1)
    return spec.compile()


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
    self_collision_margin: float = 0.002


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
            self.base_limits.append(mink.CollisionAvoidanceLimit(
                self.model, self_collision_pairs(robot, self.model),
                minimum_distance_from_collisions=o.self_collision_margin, collision_detection_distance=0.02))
        if o.floor_limit:
            self.base_limits.append(mink.CollisionAvoidanceLimit(
                self.model, [(robot_collision_geoms(self.model), [FLOOR_GEOM])],
                minimum_distance_from_collisions=0.0, collision_detection_distance=0.01))

    def limits(self, dt: float, with_velocity: bool) -> list:
        if not (with_velocity and self.options.velocity_limit and self.velocity_limits):
            return self.base_limits
        return self.base_limits + [mink.VelocityLimit(self.model, self.velocity_limits)]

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
        pinned_cost = [c * np.array([1, 1, 4, 2, 2, 1]) * 3.0 for c in swing_cost]
        poses = [fr.pose for fr in targets.frames]
        damping = self.robot.config.ik_damping
        conf = self.configuration
        conf.update(self.initial_q(targets))

        qpos = np.empty((T, self.model.nq))
        pinned = np.zeros((T, 2), bool)
        pin_pose = [None, None]
        limits_first = self.limits(dt, with_velocity=False)
        limits_run = self.limits(dt, with_velocity=True)
        for t in range(T):
            for task, pose in zip(tasks, poses):
                task.transform_target_to_world = SE3(pose[t])
            if o.pinned_feet:
                for s in range(n_feet):
                    if targets.contacts[t, s]:
                        if pin_pose[s] is None:
                            pin_pose[s] = self._flat_on_floor(foot_frames[s], t, conf)
                        foot_tasks[s].transform_target_to_world = pin_pose[s]
                        foot_tasks[s].cost[:] = pinned_cost[s]
                        pinned[t, s] = True
                    else:
                        pin_pose[s] = None
                        foot_tasks[s].cost[:] = swing_cost[s]
            n_iter = o.first_frame_iterations if t == 0 else o.iterations
            limits = limits_first if t == 0 else limits_run
            for _ in range(n_iter):
                v = mink.solve_ik(conf, all_tasks, dt, SOLVER, damping=damping, limits=limits)
                conf.integrate_inplace(v, dt)
            qpos[t] = conf.q
        return qpos, pinned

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
        pos = np.array([xpos[0], xpos[1], 0.0])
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
