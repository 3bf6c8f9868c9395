"""Whole-body IK for balance with mink: a CoM task, foot frame tasks and a posture task.

One solve moves the robot (free joint included) so that its centre of mass projects onto a
target point, the named feet keep given poses, the rest stays near a reference posture and,
when asked, no joint needs more holding torque than it has, all within joint limits. The repair and the constructed test motions both use it.
"""

from __future__ import annotations

import mink
import numpy as np

from humotion.sim.scene import SimRobot
from humotion.sim.settings import RepairSettings, default_settings


class BalanceIK:
    """Re-solve one frame: CoM over a target, feet where told, posture near a reference."""

    def __init__(self, sim: SimRobot, settings: RepairSettings | None = None):
        self.sim = sim
        self.settings = settings or default_settings().repair
        s = self.settings
        self.configuration = mink.Configuration(sim.model)
        self.com_task = mink.ComTask(cost=np.array([s.com_cost, s.com_cost, 0.0]))
        self.foot_names = {side: sim.body_name(b) for side, b in sim.foot_bodies.items()}
        self.foot_tasks = {
            side: mink.FrameTask(name, "body", position_cost=s.foot_cost, orientation_cost=s.foot_cost)
            for side, name in self.foot_names.items()
        }
        self.posture_task = mink.PostureTask(sim.model, cost=s.posture_cost)
        self.limits = [mink.ConfigurationLimit(sim.model)]

    def foot_pose(self, qpos: np.ndarray, side: str) -> mink.SE3:
        """World pose of the ``side`` foot body at configuration ``qpos`` (nq,)."""
        self.configuration.update(np.asarray(qpos, float))
        return self.configuration.get_transform_frame_to_world(self.foot_names[side], "body")

    def com(self, qpos: np.ndarray) -> np.ndarray:
        """(3,) whole-body CoM at ``qpos``."""
        self.configuration.update(np.asarray(qpos, float))
        return self.configuration.data.subtree_com[0].copy()

    def solve(self, q_start: np.ndarray, q_posture: np.ndarray, com_xy=None,
              feet: dict[str, mink.SE3] | None = None, iterations: int | None = None,
              hold: mink.Task | None = None) -> np.ndarray:
        """(nq,) configuration solving the tasks, starting from ``q_start``.

        Args:
            q_start: (nq,) initial guess (e.g. the previous frame's solution).
            q_posture: (nq,) reference posture (e.g. the original plan frame).
            com_xy: (2,) target of the CoM projection, metres; no CoM task when None.
            feet: side -> target pose of that foot body; feet not named are free.
            iterations: IK iterations (settings.ik_iterations when None).
            hold: a task keeping joints' holding torques under their limits
                (:class:`humotion.sim.holding.HoldingTorqueTask`); none when None.
        """
        cfg = self.configuration
        q0 = np.asarray(q_start, float).copy()
        lo, hi = self.sim.model.jnt_range[:, 0], self.sim.model.jnt_range[:, 1]
        for j in range(self.sim.model.njnt):  # a start outside limits would make the QP infeasible
            if self.sim.model.jnt_limited[j] and int(self.sim.model.jnt_type[j]) in (2, 3):
                a = self.sim.model.jnt_qposadr[j]
                q0[a] = np.clip(q0[a], lo[j] + 1e-6, hi[j] - 1e-6)
        cfg.update(q0)
        self.posture_task.set_target(np.asarray(q_posture, float))
        tasks = [self.posture_task]
        if com_xy is not None:
            c = cfg.data.subtree_com[0].copy()
            c[:2] = com_xy
            self.com_task.set_target(c)
            tasks.append(self.com_task)
        for side, pose in (feet or {}).items():
            self.foot_tasks[side].set_target(pose)
            tasks.append(self.foot_tasks[side])
        if hold is not None:
            tasks.append(hold)
        dt = self.settings.ik_dt
        for _ in range(iterations or self.settings.ik_iterations):
            vel = mink.solve_ik(cfg, tasks, dt, "daqp", damping=1e-3, limits=self.limits)
            cfg.integrate_inplace(vel, dt)
            if np.linalg.norm(vel) * dt < 1e-5:
                break
        return cfg.q.copy()
