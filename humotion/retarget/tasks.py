"""One mink task for all retarget frames plus the posture: :class:`StackedFrameTask`.

mink's FrameTask computes one frame's body-twist error and Jacobian per Python object; with a
dozen frames per robot that bookkeeping dominates a solve. This task stacks every driven frame
(world-frame position and rotation-vector errors, MuJoCo's world Jacobians) and the posture
rows into one weighted residual that :func:`mink.solve_ik` consumes directly
(``compute_qp_residual``), so one solve per frame stays cheap. The error model matches
FrameTask's to first order (for the small per-frame corrections of warm-started tracking).
"""

from __future__ import annotations

from mink.tasks.task import BaseTask, Objective
import mujoco
import numpy as np


def rotation_log(R: np.ndarray) -> np.ndarray:
    """(K, 3) rotation vectors of (K, 3, 3) rotation matrices."""
    tr = np.clip((R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0) * 0.5, -1.0, 1.0)
    angle = np.arccos(tr)
    w = np.empty((len(R), 3))
    w[:, 0] = R[:, 2, 1] - R[:, 1, 2]
    w[:, 1] = R[:, 0, 2] - R[:, 2, 0]
    w[:, 2] = R[:, 1, 0] - R[:, 0, 1]
    s = np.sin(angle)
    small = s < 1e-6
    scale = np.where(small, 0.5, angle / (2.0 * np.where(small, 1.0, s)))
    w *= scale[:, None]
    return w


class StackedFrameTask(BaseTask):
    """Position + orientation targets for K robot frames and a posture, as one residual.

    Attributes:
        cost: (K, 6) per-frame costs, position xyz then orientation xyz (world axes).
        pos_target: (K, 3) target positions, metres, world frame.
        rot_target: (K, 3, 3) target rotations, world frame.
        posture_cost: cost on each hinge's distance to ``posture_target`` (1/rad).
        smooth_cost: cost on the change of joint velocity from the previous step (``previous``,
            a displacement per step): damps the bang-bang of speed-limited tracking (jitter).
    """

    def __init__(self, model: mujoco.MjModel, frames: list[tuple[str, str]], posture: np.ndarray,
                 posture_cost: float, posture_dofs: np.ndarray, posture_qadr: np.ndarray):
        self.model = model
        self.kinds = [kind for _, kind in frames]
        obj = {"site": mujoco.mjtObj.mjOBJ_SITE, "body": mujoco.mjtObj.mjOBJ_BODY, "geom": mujoco.mjtObj.mjOBJ_GEOM}
        self.ids = [mujoco.mj_name2id(model, obj[kind], name) for name, kind in frames]
        K = len(frames)
        self.cost = np.zeros((K, 6))
        self.pos_target = np.zeros((K, 3))
        self.rot_target = np.tile(np.eye(3), (K, 1, 1))
        self.posture_target = np.asarray(posture, float).copy()
        self.posture_cost = float(posture_cost)
        self.posture_dofs = np.asarray(posture_dofs, int)
        self.smooth_cost = 0.0
        self.previous = np.zeros(model.nv)
        self.posture_qadr = np.asarray(posture_qadr, int)
        self._jac = np.zeros((K, 6, model.nv))
        self._e = np.zeros((K, 6))
        n_rows = 6 * K + 2 * len(self.posture_dofs)
        self._W = np.zeros((n_rows, model.nv))
        self._err = np.zeros(n_rows)
        self._posture_rows = np.zeros((len(self.posture_dofs), model.nv))
        self._posture_rows[np.arange(len(self.posture_dofs)), self.posture_dofs] = 1.0
        for kind in ("site", "body", "geom"):
            rows = np.array([r for r, k in enumerate(self.kinds) if k == kind], int)
            setattr(self, f"_{kind}_rows", rows)
            setattr(self, f"_{kind}_ids", np.array(self.ids, int)[rows] if len(rows) else rows)

    def frame_poses(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(K, 3) positions and (K, 3, 3) rotations of the frames now."""
        pos = np.empty((len(self.ids), 3))
        rot = np.empty((len(self.ids), 9))
        for sel, ids, xpos, xmat in ((self._site_rows, self._site_ids, data.site_xpos, data.site_xmat),
                                     (self._body_rows, self._body_ids, data.xpos, data.xmat),
                                     (self._geom_rows, self._geom_ids, data.geom_xpos, data.geom_xmat)):
            if len(ids):
                pos[sel] = xpos[ids]
                rot[sel] = xmat[ids]
        return pos, rot.reshape(-1, 3, 3)

    def errors(self, data: mujoco.MjData) -> np.ndarray:
        """(K, 6) current - target: position (m) and rotation vector (rad), world frame
        (rotation rows only where an orientation cost is set, else 0)."""
        return self._errors(data).copy()

    def _errors(self, data: mujoco.MjData) -> np.ndarray:
        """:meth:`errors` into a buffer reused by every call."""
        pos, rot = self.frame_poses(data)
        e = self._e
        e[:, :3] = pos - self.pos_target
        e[:, 3:] = rotation_log(rot @ np.transpose(self.rot_target, (0, 2, 1)))
        e[:, 3:] *= self.cost[:, 3:] > 0
        return e

    def _jacobians(self, data: mujoco.MjData) -> np.ndarray:
        m, jac = self.model, self._jac
        for k, (i, kind) in enumerate(zip(self.ids, self.kinds)):
            if kind == "site":
                mujoco.mj_jacSite(m, data, jac[k, :3], jac[k, 3:], i)
            elif kind == "body":
                mujoco.mj_jacBody(m, data, jac[k, :3], jac[k, 3:], i)
            else:
                mujoco.mj_jacGeom(m, data, jac[k, :3], jac[k, 3:], i)
        return jac

    def compute_qp_residual(self, configuration):
        # Rows with zero cost stay in as zero rows: cheaper than selecting the others.
        data = configuration.data
        K6 = 6 * len(self.ids)
        c = self.cost.reshape(-1)
        W = self._W
        np.multiply(self._jacobians(data).reshape(K6, -1), c[:, None], out=W[:K6])
        P = len(self.posture_dofs)
        rows = K6
        if self.posture_cost > 0 and P:
            W[rows:rows + P] = self.posture_cost * self._posture_rows
            rows += P
        if self.smooth_cost > 0 and P:
            W[rows:rows + P] = self.smooth_cost * self._posture_rows
            rows += P
        return W[:rows], self.weighted_errors(data), 0.0

    def weighted_errors(self, data: mujoco.MjData) -> np.ndarray:
        """The residual's right-hand side (rows of :meth:`compute_qp_residual`): minus each
        frame error times its cost, then the posture and smoothing rows; no Jacobian."""
        K6 = 6 * len(self.ids)
        err = self._err
        np.multiply(self._errors(data).reshape(-1), -self.cost.reshape(-1), out=err[:K6])
        P = len(self.posture_dofs)
        rows = K6
        if self.posture_cost > 0 and P:
            q = data.qpos
            err[rows:rows + P] = -self.posture_cost * (q[self.posture_qadr] - self.posture_target[self.posture_qadr])
            rows += P
        if self.smooth_cost > 0 and P:
            err[rows:rows + P] = self.smooth_cost * self.previous[self.posture_dofs]
            rows += P
        return err[:rows]

    def compute_qp_objective(self, configuration):
        W, err, _ = self.compute_qp_residual(configuration)
        return Objective(W.T @ W, -err @ W)


def objective(conf, tasks: list) -> tuple[float, float]:
    """(the summed squared weighted residual of ``tasks`` at ``conf``, what each solve lowers;
    that of ``tasks[0]``, the stacked frame task, alone). The others are mink tasks (the CoM
    centring)."""
    err = tasks[0].weighted_errors(conf.data)
    own = float(err @ err)
    return own + sum(float(e @ e) for e in (t.cost * t.compute_error(conf) for t in tasks[1:])), own

