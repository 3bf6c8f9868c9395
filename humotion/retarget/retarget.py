"""`retarget(motion, robot) -> RetargetResult`: a human Motion onto a robot MJCF.

Steps: map onto the canonical skeleton, build scaled ground-aligned targets and foot contacts
(:mod:`humotion.retarget.targets`), solve frame-by-frame IK with all limits
(:mod:`humotion.retarget.ik`), measure the result (:mod:`humotion.retarget.metrics`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from humotion.errors import InputError
from humotion.motion.canonical import to_canonical
from humotion.motion.motion import Motion
from humotion.motion.robot_motion import RobotMotion
from humotion.retarget.ik import IkOptions, IkSolver
from humotion.retarget.keyposes import KeyPoses, KeyPoseSolver, reference_com, reference_posture
from humotion.retarget.metrics import MetricsEvaluator, RetargetMetrics
from humotion.retarget.robots import Robot, load_robot
from humotion.retarget.targets import Targets, build_targets


@dataclass
class RetargetResult:
    """A retargeted clip.

    Attributes:
        motion: the robot trajectory (qpos (T, nq), per-frame IK residuals in metres).
        metrics: its quality figures.
        targets: the scaled human targets and contacts it was solved against.
        keys: the key poses the motion was anchored on (None when solved without keys).
    """

    motion: RobotMotion
    metrics: RetargetMetrics
    targets: Targets
    keys: KeyPoses | None = None


class Retargeter:
    """Reusable retargeter for one robot (builds the IK model, tasks and limits once)."""

    def __init__(self, robot: Robot | str, options: IkOptions | None = None):
        self.robot = robot if isinstance(robot, Robot) else load_robot(robot)
        self.solver = IkSolver(self.robot, options)
        self.evaluator = MetricsEvaluator(self.robot, self.solver.model, self.solver.velocity_limits)
        self.key_solver = KeyPoseSolver(self.solver)

    def __call__(self, motion: Motion, key_frames: np.ndarray | None = None,
                 key_hint: KeyPoses | None = None, hand_contact: bool = False,
                 given: np.ndarray | None = None, key_joints: np.ndarray | None = None) -> RetargetResult:
        """Retarget ``motion``; with ``key_frames`` (K,) frame indices, each key is solved on
        its own first (:mod:`humotion.retarget.keyposes`) and the motion tracked through them.
        ``key_hint``: the same keys solved for another candidate through the same keyframes:
        its solutions are the seeds (much faster than the full set of seeds). ``hand_contact``:
        and ``given`` (T, 21): see :func:`humotion.retarget.targets.build_targets`. ``key_joints``
        (T, 21): the joints each key gives (see :meth:`KeyPoseSolver.solve`)."""
        start = time.perf_counter()
        canon = to_canonical(motion)
        if canon.num_frames < 1:
            raise InputError("motion has no frames", path=motion.source or None)
        if given is not None and np.shape(given) != canon.mask.shape:
            given = None  # not on this motion's frames and joints: measure the motion itself
        if key_joints is not None and np.shape(key_joints) != canon.mask.shape:
            key_joints = None
        targets = build_targets(canon.positions, canon.mask, canon.fps, self.robot, hand_contact=hand_contact,
                                given=given, key_joints=key_joints)
        keys = reference = com_path = None
        if key_frames is not None and len(key_frames):
            keys = self.key_solver.solve(targets, np.asarray(key_frames, int), human=targets.human, hint=key_hint,
                                         given=key_joints)
            reference = reference_posture(keys, canon.num_frames, self.solver.hinge_qadr)
            com_path = reference_com(keys, canon.num_frames, self.solver.model, self.solver.centre_task.limit.root)
        qpos, pinned = self.solver.solve(targets, canon.fps, reference=reference, com_path=com_path)
        metrics, residuals = self.evaluator.evaluate(qpos, canon.fps, targets, pinned)
        elapsed = time.perf_counter() - start
        metrics.frames_per_second = canon.num_frames / max(elapsed, 1e-9)
        robot_motion = RobotMotion(
            qpos=qpos,
            fps=canon.fps,
            joint_names=self.robot.joint_names,
            robot=self.robot.name,
            has_free_joint=True,
            ik_residuals=residuals,
            meta={"source": motion.source, "action": motion.action, "scale": targets.scale_info,
                  "mjcf": str(self.robot.mjcf)},
        )
        return RetargetResult(motion=robot_motion, metrics=metrics, targets=targets, keys=keys)


def retarget(motion: Motion, robot: Robot | str, options: IkOptions | None = None) -> RetargetResult:
    """Retarget ``motion`` (any skeleton the canonical mapping knows) onto ``robot``.

    Args:
        motion: human joint locations (T, J, 3), metres, z-up, +x forward.
        robot: a Robot, or a name / MJCF path for :func:`load_robot`.
        options: IK settings (limits on by default).
    Returns:
        RetargetResult with the RobotMotion (qpos (T, nq) floating base first) and metrics.
    """
    return Retargeter(robot, options)(motion)


def stand_motion(frames: int = 30, fps: float = 30.0) -> Motion:
    """A human standing still in the bundled ``stand`` pose (feet on the floor), for smoke tests."""
    from humotion.motion.canonical import CANONICAL
    from humotion.motion.poses import pose

    pos = np.repeat(pose("stand")[None], frames, axis=0)
    return Motion(pos, fps, CANONICAL, action="stand", source="stand")
