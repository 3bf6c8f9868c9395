"""Translational Jacobians of many points at once, from MuJoCo's motion dofs (``cdof``).

``mj_jac`` gives one point's Jacobian per call; the collision rows of the retarget IK need a
dozen a solve. For a point ``p`` on body ``b``, MuJoCo's Jacobian column of a dof ``i`` that
moves ``b`` is ``cdof[i, 3:] + cdof[i, :3] x (p - subtree_com[root(b)])`` (the dof's
6D motion at the centre of mass of the kinematic tree), and zero for the other dofs; this
module evaluates that for all points in a few array operations. ``data`` must hold
``mj_kinematics`` and ``mj_comPos`` results (a mink Configuration does after ``update``).
"""

from __future__ import annotations

import mujoco
import numpy as np


class PointJacobians:
    """Batched ``mj_jac`` (translational part) for one model."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        moves = np.zeros((model.nbody, model.nv))  # moves[b, i]: dof i moves body b
        for i in range(model.nv):
            moves[model.dof_bodyid[i], i] = 1.0
        for b in range(1, model.nbody):  # bodies come after their parents
            moves[b] += moves[model.body_parentid[b]]
        self.moves = np.minimum(moves, 1.0)
        self.root = model.body_rootid.copy()

    def __call__(self, data: mujoco.MjData, bodies: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Jacobians of ``points`` fixed to ``bodies``.

        Args:
            bodies: (N,) body ids.
            points: (N, 3) world-frame points, m.
        Returns:
            (N, 3, nv): d(point velocity, world frame) / d(qvel).
        """
        cdof_t = data.cdof.T  # (6, nv): angular rows, then linear
        o = points - data.subtree_com[self.root[bodies]]  # (N, 3)
        # ang x o = -[o]x ang, with [o]x the cross-product matrix of o.
        skew = np.zeros((len(o), 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -o[:, 2], o[:, 1], -o[:, 0]
        skew -= skew.transpose(0, 2, 1)
        jac = cdof_t[3:] - skew @ cdof_t[:3]  # (N, 3, nv)
        jac *= self.moves[bodies][:, None, :]
        return jac

    def along(self, data: mujoco.MjData, bodies: np.ndarray, points: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Rows ``direction . J(point)``: the rate of each point's motion along a direction.

        Args:
            bodies: (N,) body ids; points: (N, 3) world-frame points, m; directions: (N, 3).
        Returns:
            (N, nv).
        """
        cdof = data.cdof  # (nv, 6)
        o = points - data.subtree_com[self.root[bodies]]
        n = directions
        # n . (lin + ang x o) = n . lin + (o x n) . ang
        oxn = o[:, [1, 2, 0]] * n[:, [2, 0, 1]] - o[:, [2, 0, 1]] * n[:, [1, 2, 0]]
        rows = n @ cdof[:, 3:].T + oxn @ cdof[:, :3].T
        rows *= self.moves[bodies]
        return rows
