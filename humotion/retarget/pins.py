"""Pinning a planted foot: :class:`FootPinTask`, used as an equality constraint of the IK."""

from __future__ import annotations

import mink
import mujoco
import numpy as np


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

    def slip(self, data) -> float:
        """How far (m) the frame is now from its pinned horizontal position."""
        return float(np.hypot(*(self._pose(data)[0][:2] - self.target[:2])))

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
