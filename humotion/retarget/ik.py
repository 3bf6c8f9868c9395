"""Frame-by-frame differential IK on mink, warm-started, with all limits as QP constraints.

One :func:`mink.solve_ik` per frame with ``dt = 1 / fps`` and ``limits=[JointBoxLimit (mink's
ConfigurationLimit, VelocityLimit and FreeJointVelocityLimit as one set of rows: joint ranges,
servo speeds, base speed; for playback also acceleration bounds), CollisionLimit (mink's
CollisionAvoidanceLimit: self-collision pairs and the robot against a floor plane), and for
playback SupportLimit (the CoM over the planted feet)]``. One stacked task drives every mapped
frame and the posture. While the human foot is in contact the robot's sole is pinned (x, y,
heading as equality constraints; its height once it has settled level on the floor), where it
was when it came down flat. When the pins and the limits cannot all hold, the optional bounds
give way first (acceleration, CoM, collision push-out), then the pins turn soft.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from humotion.motion.rotations import matrix_from_quat
from humotion.retarget.balance import SupportCentreTask, SupportLimit
from humotion.retarget.floor import FloorClearance
from humotion.retarget.limits import (
    FLOOR_GEOM,
    SOLE_CORNER,
    SUPPORT_POINT,
    CollisionLimit,
    JointBoxLimit,
    floor_pair_geoms,
    ik_model,
    self_collision_pairs,
)
from humotion.retarget.pins import FootPinTask
from humotion.retarget.robots import Robot, collision_geoms
from humotion.retarget.targets import Targets, sole_corners
from humotion.retarget.tasks import StackedFrameTask

SOLVER = "daqp"
FIRST_DT = 0.2
# The first frame's solves damp at most this: they settle one pose, where a config's heavier
# damping (against frame-to-frame chatter in the tracking) only slows the light targets (a head
# at weight 0.2 took the 60-solve cap at 1e-2, 14 solves at 1e-3).
FIRST_DAMPING = 1e-3
# The first frame's steps turn no hinge more than a cap (rad) once one has overshot into a
# configured pair or turned back on the step before (cosine below -0.5): FIRST_REACH at first,
# halved at each further turn back, grown 1.5x (up to FIRST_REACH) by each step that does not. A
# 0.2 s step at 10 rad/s allows 2 rad: hands that must pass the thighs to hang (an MJX G1's arms,
# with the pelvis's orientation weighed 15) swung 1.5-2 rad a solve into the pairs until the step
# halvings ran out 16 solves in, and the next frame jumped 0.29 rad; at a straight knee that can
# bend both ways, with its sole pinned, a bow's Gauss-Newton steps flipped the knee by 0.25 rad
# each solve and never settled (0.2 rad from where 400 solves end). Capped from the start, the
# CMU 2020's stand ran out of solves unsettled (its ankles then 1.13x their motors).
FIRST_REACH = 0.5
FIRST_DT_MIN = FIRST_DT / 64  # the first frame's step, halved where it overshoots into a collision, ends here
PIN_SUBSTEPS = 16  # sub-steps leaving a pinned sole off its pin: re-solved in twice as many, up to this


@dataclass
class IkOptions:
    """Solver settings.

    Attributes:
        velocity_limit, collision_limit, floor_limit: turn the limits on/off (benchmarks).
        playback: a motion the robot will play: the config's ``playback:`` speed and
            acceleration limits (torque left to move the load) instead of the servo's speeds,
            and the CoM kept over the pinned feet.
        iterations: solves per frame (1 = one warm-started step per frame).
        first_frame_iterations: solves to converge the first frame from the posture.
        pinned_feet: pin planted feet (else they just track the human foot).
        smoothing: cost (1/rad) on changing a joint's step from the previous frame's (less jitter).
        max_step, max_substeps: a frame whose largest joint step exceeds max_step (rad) is
            re-solved in up to max_substeps sub-steps (collision limits re-linearised).
        limit_safety: the QP's speed limits sit this fraction inside the robot's (solver tolerance).
        range_safety: the QP's joint ranges sit this far (rad) inside the robot's.
        collision_gain: fraction of a collision pair's gap (beyond the config's margin) one step may close.
        touchdown_height, touchdown_tilt: a landing foot is pinned once its lowest sole corner is
            within touchdown_height (m) of the floor and its highest within touchdown_tilt more.
        support_margin: with ``playback``, the CoM is kept this far (m) inside the support polygon
            of the pinned feet (:class:`humotion.retarget.balance.SupportLimit`).
        release_height: a pinned foot whose lowest point ends a frame higher than this (m) has
            left the floor (the leg could not hold it down): it is unpinned and lands again.
        pin_slip: a step that leaves a pinned sole farther than this (m) from its pin, or above
            release_height, or a landing one not down, is redone in sub-steps.
        path_only: keep the human's path and leave the timing to the retimer
            (:mod:`humotion.sim.retime`, time-optimal under the speed, acceleration and torque
            limits): no acceleration bound and only a loose speed bound per step
            (``path_speed_factor`` x the servo's, against a jump to another IK branch), where the
            playback bounds would make the robot lag the path (and miss the keys) instead of
            taking longer. Joint ranges, collisions, the feet and, with ``playback``, the CoM
            bound stay.
        reference_weight: posture cost (1/rad) toward a per-frame reference posture (the key
            poses eased in joint space, :func:`humotion.retarget.keyposes.reference_posture`):
            it holds each limb on its keys' IK branch (on six bundled and benchmark gestures, at
            0.05 and without a per-step bound the tracking jumped to another shoulder branch
            between keys at up to 58 rad/s; at 1.0 with the 2x bound the peak was 6 rad/s), while
            the hands' position cost (3/m) still shapes the path.
        balance_weight: with ``playback``, cost (1/m) on the CoM's ground projection away from
            the centre of the planted feet (:class:`humotion.retarget.balance.SupportCentreTask`),
            in the key solves and a tracking without keys: the body keeps its weight over the
            feet while an arm reaches, instead of leaning to the support limit's margin.
        com_path_weight: with ``playback`` and key solutions, the same cost toward the key
            solutions' CoM eased from key to key (``solve(com_path=)``) in the tracking. At the
            centre weight, a G1 whose elbow stopped at its limit while the human's arms came
            down leaned back until its CoM sat at the heel edge, and tipped over in physics
            (arms-up-down, raise-alternate); a stronger pull to the centre itself fought the keys
            (a bow's CoM is ahead of the centre: its hands missed by 40-50 mm).
    """

    velocity_limit: bool = True
    playback: bool = False
    collision_limit: bool = True
    floor_limit: bool = True
    iterations: int = 1
    first_frame_iterations: int = 60
    pinned_feet: bool = True
    hard_pins: bool = True
    touchdown_height: float = 0.004
    touchdown_tilt: float = 0.004
    release_height: float = 0.0045
    pin_slip: float = 0.0005
    support_margin: float = 0.015
    collision_gain: float = 0.5
    floor_margin: float = 0.001
    floor_detection_distance: float = 0.02
    base_linear_speed: float = 1.0
    base_speed_headroom: float = 1.5
    max_step: float = 0.25
    smoothing: float = 0.0
    max_substeps: int = 4
    limit_safety: float = 1e-3
    range_safety: float = 1e-5
    base_angular_speed: float = 2.0
    path_only: bool = False
    path_speed_factor: float = 2.0
    reference_weight: float = 1.0
    balance_weight: float = 4.0
    com_path_weight: float = 12.0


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
        o = self.options
        if o.path_only:
            # Loose per-step bounds: the retimer sets the pace; these only keep a limb from
            # jumping to another branch of its IK between two frames.
            self.velocity_limits = {j: v * o.path_speed_factor for j, v in robot.velocity_limits().items()}
        else:
            self.velocity_limits = robot.velocity_limits(playback=o.playback)
        self._box_limit = None
        hinges = [j for j in range(self.model.njnt) if int(self.model.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE)]
        self._hinge_dofs = self.model.jnt_dofadr[hinges]
        self._hinge_qadr = self.model.jnt_qposadr[hinges]
        self.hinge_qadr = self._hinge_qadr
        o = self.options
        self.base_limits = [mink.ConfigurationLimit(self.model, min_distance_from_limits=o.range_safety)]
        groups = []
        if o.collision_limit and robot.config.collision_pairs:
            groups.append((self_collision_pairs(robot, self.model), robot.config.collision_margin,
                           robot.config.collision_distance, o.collision_gain))
        if o.floor_limit:
            # Margin 0 for the floor: planted soles are held floor_margin above it, so a slightly
            # tilting held sole never has to climb against its own height constraint.
            groups.append(([(floor_pair_geoms(robot, self.model), [FLOOR_GEOM])], 0.0,
                           o.floor_detection_distance, 0.85))
        self._collision_limit = CollisionLimit(self.model, groups, rest=robot.reference_qpos) if groups else None
        if groups:
            self.base_limits.append(self._collision_limit)
        self._floor = self.model.geom(FLOOR_GEOM).id
        pairs = np.array(self._collision_limit.geom_id_pairs if self._collision_limit else [], int).reshape(-1, 2)
        self._self_pairs = pairs[(pairs != self._floor).all(axis=1)]
        rb = self.model.geom_rbound
        self._self_rsum2 = (rb[self._self_pairs[:, 0]] + rb[self._self_pairs[:, 1]]) ** 2
        # Watched for the below-the-floor fix-up: sole corners stand in for the foot geoms.
        self._floor_geoms = np.array(floor_pair_geoms(robot, self.model), int)
        self._fromto = np.empty(6)
        # Height of each sole frame when its foot's lowest corner sits at the floor margin.
        self._sole_z = [o.floor_margin - sole_corners(robot, f)[:, 2].min() for f in robot.config.feet]
        self._corners = [[g for g in range(self.model.ngeom)
                          if (self.model.geom(g).name or "").startswith(f"{SOLE_CORNER}{f.side}_")]
                         for f in robot.config.feet]
        bearing = [[g for g in range(self.model.ngeom)
                    if (self.model.geom(g).name or "").startswith(f"{SUPPORT_POINT}{f.side}_")]
                   for f in robot.config.feet]
        self._support = SupportLimit(self.model, robot.config.root_body, bearing, margin=o.support_margin)
        self.centre_task = SupportCentreTask(self._support, self._centre_cost(None))
        foot_geoms = [[g for n in f.geoms for g in collision_geoms(self.model, n)] for f in robot.config.feet]
        lim = self._collision_limit
        if lim is not None:
            left, right = (lim.pairs_with(c) for c in self._corners)
            self._corner_pairs = {(): np.zeros_like(left), (0,): left, (1,): right, (0, 1): left | right}
            # Two planted feet cannot move apart (their x, y are pinned): their pairs get no rows,
            # or a stance narrower than the margin would make every solve infeasible.
            pairs = lim._pair_array
            self._feet_pairs = (np.isin(pairs[:, 0], foot_geoms[0]) & np.isin(pairs[:, 1], foot_geoms[1])) | \
                               (np.isin(pairs[:, 0], foot_geoms[1]) & np.isin(pairs[:, 1], foot_geoms[0]))
        self._foot_floor = [FloorClearance(self.model, g, self._floor) for g in foot_geoms]

    def limits(self, targets: Targets, fps: float) -> list:
        """The QP limits for a clip: joint ranges, collisions, servo speeds, and a base speed
        limit (the root target's top speed with headroom: it only stops wild jumps)."""
        o = self.options
        if not (o.velocity_limit and self.velocity_limits):
            return self.base_limits + ([self._support] if o.path_only and o.playback else [])
        root = targets.frames[0].pose[:, 4:]
        top = float(np.linalg.norm(np.diff(root, axis=0), axis=1).max() * fps) if len(root) > 1 else 0.0
        if self._box_limit is None:
            # Ranges, servo speeds (0.1 % inside the servo's limit, so the QP solver's tolerance
            # never shows as a violation) and the base speed, as one set of QP rows.
            self._box_limit = JointBoxLimit(
                self.model, {j: v * (1.0 - o.limit_safety) for j, v in self.velocity_limits.items()},
                base_linear=o.base_linear_speed, base_angular=o.base_angular_speed,
                min_distance_from_limits=o.range_safety,
                accelerations=self.robot.acceleration_limits() if o.playback and not o.path_only else None)
        self._box_limit.base_linear = max(o.base_linear_speed, o.base_speed_headroom * top)
        return [self._box_limit] + self.base_limits[1:] + ([self._support] if o.playback else [])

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

    def stacked_task(self, targets: Targets) -> StackedFrameTask:
        """All driven frames and the posture as one task (costs from the targets)."""
        m = self.model
        hinges = [j for j in range(m.njnt) if int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_FREE)]
        task = StackedFrameTask(
            m, [(fr.name, fr.kind) for fr in targets.frames], self.posture_q, self.robot.config.posture_weight,
            posture_dofs=m.jnt_dofadr[hinges], posture_qadr=m.jnt_qposadr[hinges])
        for k, fr in enumerate(targets.frames):
            task.cost[k, :3] = fr.position_weight
            task.cost[k, 3:] = fr.orientation_weight
        return task

    def solve(self, targets: Targets, fps: float, reference: np.ndarray | None = None,
              reference_weight: float | None = None,
              com_path: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Run the IK over all frames.

        Args:
            targets: scaled human targets (the last two frames are the left and right soles).
            fps: frames per second (the velocity limits act per frame, dt = 1 / fps).
            reference: (T, nq) per-frame posture reference (the key poses eased in joint space,
                :func:`humotion.retarget.keyposes.reference_posture`) instead of the fixed
                posture; the first frame starts from it.
            reference_weight: the posture cost toward ``reference``, one number or (T,) per frame
                (default: the options').
            com_path: (T, 2) in playback, the ground point the CoM is pulled to in each frame
                (the key solutions' CoM eased between keys,
                :func:`humotion.retarget.keyposes.reference_com`), at ``com_path_weight``,
                instead of the centre of the planted feet.
        Returns:
            qpos (T, nq) float64, pinned (T, 2) bool (robot foot pinned on the floor).
        """
        o = self.options
        dt = 1.0 / fps
        T = len(targets.contacts)
        task = self.stacked_task(targets)
        task.smooth_cost = o.smoothing
        task.previous[:] = 0.0
        K = len(targets.frames)
        feet = [K - 2, K - 1]
        foot_frames = targets.frames[-2:]
        swing_cost = [task.cost[k].copy() for k in feet]
        pinned_cost = [c * np.array([1, 1, 4, 2, 2, 1]) * 20.0 for c in swing_cost]
        pinned_soft = [c * np.array([0.0, 0.0, 4.0, 1.0, 1.0, 0.0]) for c in pinned_cost]
        # A late foot comes down firmly and level (height x15, tilt x6 the swing weights): held in
        # 96 % of the human's contact frames on the benchmark clips, against 93 % at x2 / x1. Not
        # in playback: with its slow joints a hard landing drags the whole body along (the
        # gesture clips pass less often, the hands lag further).
        landing = [1.0, 1.0, 2.0, 1.0, 1.0, 1.0] if o.playback else [1.0, 1.0, 15.0, 6.0, 6.0, 1.0]
        landing_cost = [c * np.array(landing) for c in swing_cost]
        pos = np.stack([fr.pose[:, 4:] for fr in targets.frames], axis=1)  # (T, K, 3)
        rot = np.stack([matrix_from_quat(fr.pose[:, :4]) for fr in targets.frames], axis=1)  # (T, K, 3, 3)
        damping = self.robot.config.ik_damping
        first_damping = min(damping, FIRST_DAMPING)
        conf = self.configuration
        start = self.initial_q(targets)
        if reference is not None:
            # Its base too: the first key's solution has the soles on their targets, and they
            # are pinned where the first frame puts them.
            start = np.array(reference[0], float)
            weights = np.broadcast_to(self.options.reference_weight if reference_weight is None else reference_weight, T)
        centre = self.centre_task
        centre.target = None
        centre.cost[:] = self._centre_cost(com_path)
        conf.update(start)
        limits = self.limits(targets, fps)

        qpos = np.empty((T, self.model.nq))
        pinned = np.zeros((T, 2), bool)
        pin = [None, None]  # (position, rotation) of each pinned sole
        hold = [None, None]
        pins = [FootPinTask(self.model, fr.name, fr.kind) for fr in foot_frames]
        for t in range(T):
            task.pos_target[:] = pos[t]
            task.rot_target[:] = rot[t]
            if reference is not None:
                task.posture_target = reference[t]
                task.posture_cost = float(weights[t])
            active = []
            for s in range(2 if o.pinned_feet else 0):
                k = feet[s]
                if not targets.contacts[t, s]:
                    pin[s] = hold[s] = None
                    task.cost[k] = swing_cost[s]
                    continue
                if pin[s] is None:
                    pose = self._flat_on_floor(task, k, rot[t, k], conf)
                    if t > 0 and not self._touched_down(conf, s):
                        # Still in the air or tilted (the robot lags the human): come down level, here.
                        task.pos_target[k], task.rot_target[k] = pose
                        task.cost[k] = landing_cost[s]
                        continue
                    pin[s] = pose
                pinned[t, s] = True
                task.pos_target[k], task.rot_target[k] = pin[s]
                if not o.hard_pins:
                    task.cost[k] = pinned_cost[s]
                    continue
                task.cost[k] = pinned_soft[s]
                pins[s].target = _xy_yaw(*pin[s])
                if hold[s] is None and pins[s].settled(conf.data, self._sole_z[s]):
                    hold[s] = float(pins[s]._pose(conf.data)[0][2])  # hold it where it settled
                pins[s].height = hold[s]
                active.append(pins[s])
            landing = [o.pinned_feet and t > 0 and bool(targets.contacts[t, s]) and not pinned[t, s] for s in range(2)]
            if self._collision_limit is not None:
                # A sole whose height is held by its pin cannot sink: no floor rows for its corners.
                held = [s for s in range(2) if pinned[t, s] and hold[s] is not None]
                skip = self._corner_pairs[tuple(held)]
                self._collision_limit.skip = skip | self._feet_pairs if pinned[t].all() else skip
                self._collision_limit.relaxed = False
            self._support.feet = self.centre_task.feet = tuple(s for s in range(2) if pinned[t, s])
            if com_path is not None:
                centre.target = com_path[t]
            box = self._box_limit
            if box is not None and box.accelerates:  # the last frame's step, for the acceleration bound
                box.previous = None if t == 0 else self._displacement(qpos[t - 1], qpos[t - 2] if t > 1 else qpos[0])
            if t == 0:
                self._settle(conf, task, first_damping, limits, active, pinned[t], feet, pinned_cost)
            for _ in range(o.iterations if t > 0 else 0):
                q_before = conf.q.copy()
                v = self._step(conf, task, dt, damping, limits, active, pinned[t], feet, pinned_cost)
                step = np.abs(v[6:]).max() * dt if len(v) > 6 else 0.0
                n = min(int(np.ceil(step / o.max_step)), o.max_substeps)
                if n == 1:
                    conf.integrate_inplace(v, dt)
                    if self._penetrating(conf) or self._feet_off(conf, targets.contacts[t], pinned[t], pins):
                        # The linearised collision limit overshot, or the step left a planted foot
                        # off the floor or off its pin: redo in sub-steps.
                        conf.update(q_before)
                        n = o.max_substeps
                if n > 1:
                    # Sub-steps re-linearise the collision limits; together they stay within v_max * dt
                    # (the acceleration bound, per frame, is not applied to them).
                    if box is not None:
                        box.previous = None
                    v = self._substeps(conf, task, dt, n, damping, limits, active, pinned[t], feet, pinned_cost)
                    while n < PIN_SUBSTEPS and self._slipped(conf, pinned[t], pins):
                        # Each sub-step holds a pin to first order only: a leg sweeping 0.17 rad
                        # under a held sole in each of 2 (dm_control's CMU on a run) left the
                        # sole 2-3 mm off its pin. Twice as many sub-steps, until they hold it.
                        conf.update(q_before)
                        n *= 2
                        v = self._substeps(conf, task, dt, n, damping, limits, active, pinned[t], feet, pinned_cost)
                task.previous = v * dt
            if o.floor_limit:
                self._lift_above_floor(conf)
            for s in range(2):
                if pinned[t, s] and self._foot_floor[s](conf.data).min() > o.release_height:
                    # The leg could not hold it down (e.g. at full stretch, or a held sole tilting
                    # onto an edge): it has left the floor and lands again, flat.
                    pinned[t, s] = False
                    pin[s] = hold[s] = None
                elif landing[s] and self._touched_down(conf, s):
                    # It came down in this frame's solve: held from here, where it landed (the pin
                    # the next frame would take from this pose). Judged before the solve, each
                    # landing lost its first frame: a run's 3-frame contacts read 2 of 3.
                    pinned[t, s] = True
                    pin[s] = self._flat_on_floor(task, feet[s], rot[t, feet[s]], conf)
            qpos[t] = conf.q
        centre.target = None
        centre.cost[:] = self._centre_cost(None)
        return qpos, pinned

    def _settle(self, conf, task, damping, limits, active, pinned, feet, pinned_cost) -> None:
        """Converge the first frame from the start pose: large steps (the collision and floor
        bounds do not depend on dt), no speed limit from a previous frame yet; each hinge's
        step capped once one has overshot into a pair or turned back (:data:`FIRST_REACH`)."""
        o = self.options
        apart = False  # the previous iterate had every configured pair apart
        first_dt = FIRST_DT
        hinges = slice(6, None) if self.robot.has_free_joint else slice(None)
        reach, previous = np.inf, None  # the step cap, from the first overshoot or turn back on
        for it in range(o.first_frame_iterations):
            q_before = conf.q.copy()
            v = self._step(conf, task, first_dt, damping, limits, active, pinned, feet, pinned_cost)
            x = v[hinges] * first_dt
            if previous is not None and x @ previous < -0.5 * np.linalg.norm(x) * np.linalg.norm(previous):
                reach = FIRST_REACH if not np.isfinite(reach) else 0.5 * reach
            elif np.isfinite(reach):
                reach = min(1.5 * reach, FIRST_REACH)
            largest = float(np.abs(x).max(initial=0.0))
            if largest > reach:
                v = v * (reach / largest)
            conf.integrate_inplace(v, first_dt)
            overlap = self._penetrating(conf)
            if overlap:
                reach = min(reach, FIRST_REACH)
                # The large step overshot the linearised collision bound: redo it in sub-steps.
                conf.update(q_before)
                v = self._substeps(conf, task, first_dt, o.max_substeps, damping, limits, active, pinned, feet,
                                   pinned_cost)
                overlap = self._penetrating(conf)
                if overlap and apart:
                    # Back to the last pose the pairs were apart in, and shorter steps: a hand that
                    # has to pass a thigh to hang (the MJX G1's, from elbows bent forward) stopped
                    # there after one solve, 0.5 m off its target, and the next frames swung it at
                    # the speed limit.
                    conf.update(q_before)
                    first_dt *= 0.5
                    if first_dt < FIRST_DT_MIN:
                        return
                    continue
            apart = not overlap
            previous = v[hinges] * first_dt
            if it > 2 and np.abs(v).max() * first_dt < 2e-4:
                return

    def _centre_cost(self, com_path) -> float:
        """The CoM centring cost: toward ``com_path`` when given, else the centre of the feet;
        0 unless the motion is for playback."""
        o = self.options
        return (o.com_path_weight if com_path is not None else o.balance_weight) if o.playback else 0.0

    def tasks(self, task: StackedFrameTask) -> list:
        """The tasks of one solve: the stacked frame task and, in playback, the CoM centring."""
        return [task, self.centre_task] if self.centre_task.cost[0] > 0 else [task]

    def _step(self, conf, task, dt, damping, limits, active, pinned, feet, pinned_cost) -> np.ndarray:
        """One solve (velocity, tangent space). When the pins and limits conflict, the optional
        bounds are let go first (the acceleration bound, the CoM bound, the collision push-out),
        and only then do the pins fall back to soft costs."""
        heights = [p.height for p in active]
        tasks = self.tasks(task)
        while True:
            for p, h in zip(active, heights):
                p.height = h
            try:
                v = self._solve_pinned(conf, tasks, dt, damping, limits, active)
            except mink.NoSolutionFound:  # no pins, and still infeasible
                v = None
            if v is not None:
                return v
            if not self._drop_optional_bound():
                break
        if not active:
            raise mink.NoSolutionFound(SOLVER)
        # Pins infeasible under the limits (e.g. a leg at full stretch): soft pins.
        for s in range(2):
            if pinned[s]:
                task.cost[feet[s]] = pinned_cost[s]
        return mink.solve_ik(conf, tasks, dt, SOLVER, damping=damping, limits=limits)

    def _substeps(self, conf, task, dt, n, damping, limits, active, pinned, feet, pinned_cost) -> np.ndarray:
        """Integrate ``dt`` in ``n`` solves (each re-linearises the collision limits); returns the
        last one's velocity."""
        for _ in range(n):
            v = self._step(conf, task, dt / n, damping, limits, active, pinned, feet, pinned_cost)
            conf.integrate_inplace(v, dt / n)
        return v

    def _drop_optional_bound(self) -> bool:
        """Let go of the acceleration bound, else of the CoM bound, else of the collision rows'
        push-out, for this frame; False when nothing is left to let go."""
        box = self._box_limit
        if box is not None and box.previous is not None:
            box.previous = None
            return True
        if self.options.playback and self._support.feet:
            self._support.feet = ()
            return True
        lim = self._collision_limit
        if lim is not None and not lim.relaxed:
            lim.relaxed = True  # a pair inside its margin cannot get out fast enough: hold it there
            return True
        return False

    def _displacement(self, q1: np.ndarray, q0: np.ndarray) -> np.ndarray:
        """(nv,) tangent-space step from q0 to q1 (hinge dofs; the base's is left at 0)."""
        out = np.zeros(self.model.nv)
        out[self._hinge_dofs] = q1[self._hinge_qadr] - q0[self._hinge_qadr]
        return out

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

    def _penetrating(self, conf) -> bool:
        """True when a configured self-collision pair overlaps now (bounding spheres first)."""
        if not len(self._self_pairs):
            return False
        d = conf.data
        g1, g2 = self._self_pairs[:, 0], self._self_pairs[:, 1]
        diff = d.geom_xpos[g1] - d.geom_xpos[g2]
        near = np.einsum("ij,ij->i", diff, diff) < self._self_rsum2
        for a, b in self._self_pairs[near]:
            if mujoco.mj_geomDistance(self.model, d, int(a), int(b), 0.0, self._fromto) < 0.0:
                return True
        return False

    def _feet_off(self, conf, contact: np.ndarray, pinned: np.ndarray, pins: list) -> bool:
        """True when a foot the human has down ends a step off the floor or its pin: a held one
        above release_height or more than pin_slip from its pin, a landing one not yet touched
        down. One linearised step of a fast joint (0.67 rad per frame at the G1's 20 rad/s at
        30 fps) leaves the foot millimetres off; sub-steps re-linearise."""
        for s in np.flatnonzero(contact):
            if pinned[s]:
                if self._foot_floor[s](conf.data).min() > self.options.release_height or \
                        pins[s].slip(conf.data) > self.options.pin_slip:
                    return True
            elif not self._touched_down(conf, int(s)):
                return True
        return False

    def _slipped(self, conf, pinned: np.ndarray, pins: list) -> bool:
        """True when a pinned sole ends a step more than pin_slip from its pin."""
        return any(pins[s].slip(conf.data) > self.options.pin_slip for s in np.flatnonzero(pinned))

    def _touched_down(self, conf, side: int) -> bool:
        """True when a foot has come down flat: its lowest sole corner within touchdown_height
        of the floor and its highest within touchdown_tilt more (a heel or toe strike first
        levels out, free to move, before it is pinned)."""
        corners = self._corners[side]
        z = conf.data.geom_xpos[corners, 2] - self.model.geom_size[corners, 0]
        o = self.options
        return z.min() <= o.touchdown_height and z.max() <= o.touchdown_height + o.touchdown_tilt

    def _lift_above_floor(self, conf: mink.Configuration) -> None:
        """Raise the base by the depth of any geom below the floor (the linearised floor limit
        can let a geom dip by a millimetre or two)."""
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

    def _flat_on_floor(self, task: StackedFrameTask, k: int, target_R: np.ndarray, conf) -> tuple:
        """Pose for a planted sole: where it is now (xy), on the floor, level (the target
        rotation with its tilt removed), turned to its current heading."""
        pos, rot = task.frame_poses(conf.data)
        R = rot[k]
        yaw_now = np.arctan2(R[1, 0], R[0, 0])
        yaw_t = np.arctan2(target_R[1, 0], target_R[0, 0])
        level = _rot_z(yaw_now - yaw_t) @ _remove_tilt(target_R)
        return np.array([pos[k, 0], pos[k, 1], self._sole_z[k - len(pos) + 2]]), level


def _xy_yaw(pos: np.ndarray, R: np.ndarray) -> np.ndarray:
    return np.array([pos[0], pos[1], np.arctan2(R[1, 0], R[0, 0])])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _remove_tilt(R: np.ndarray) -> np.ndarray:
    """R with the rotation that tilts its most vertical axis away from world z removed."""
    k = int(np.argmax(np.abs(R[2])))
    axis = R[:, k] * np.sign(R[2, k])
    v = np.cross(axis, [0, 0, 1.0])
    s, c = np.linalg.norm(v), axis[2]
    if s < 1e-9:
        return R.copy()
    u = v / s
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    fix = np.eye(3) + s * K + (1 - c) * (K @ K)  # Rodrigues: rotate `axis` onto +z
    return fix @ R
