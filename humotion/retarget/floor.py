"""Clearance of robot geoms above the floor plane z = 0, in closed form where the shape allows.

The retarget metrics ask, for every frame of a clip, how far each robot geom is above the floor.
For spheres, capsules, cylinders and boxes that is a few vector operations over all frames and
geoms at once; other shapes (meshes, ellipsoids) go through ``mj_geomDistance`` one by one,
and only where their bounding sphere comes near the floor. Distances are signed (negative:
below the floor), metres.
"""

from __future__ import annotations

import mujoco
import numpy as np

_T = mujoco.mjtGeom
CLOSED_FORM = (int(_T.mjGEOM_SPHERE), int(_T.mjGEOM_CAPSULE), int(_T.mjGEOM_CYLINDER), int(_T.mjGEOM_BOX))


class FloorClearance:
    """Signed height of each of ``geoms`` above the plane z = 0.

    Args:
        model: the MuJoCo model.
        geoms: (n,) geom ids to watch.
        floor: id of the floor plane geom (for the shapes without a closed form); it must lie at
            the origin facing +z.
    """

    def __init__(self, model: mujoco.MjModel, geoms, floor: int):
        self.model = model
        self.geoms = np.asarray(geoms, int).reshape(-1)
        self.floor = int(floor)
        if np.abs(model.geom_pos[floor]).max() > 1e-12 or np.abs(model.geom_quat[floor] - [1, 0, 0, 0]).max() > 1e-12:
            raise ValueError("FloorClearance needs the floor plane at the origin, facing +z")
        types = model.geom_type[self.geoms].astype(int)
        size = model.geom_size[self.geoms]
        self._sphere = np.flatnonzero(types == int(_T.mjGEOM_SPHERE))
        self._capsule = np.flatnonzero(types == int(_T.mjGEOM_CAPSULE))
        self._cylinder = np.flatnonzero(types == int(_T.mjGEOM_CYLINDER))
        self._box = np.flatnonzero(types == int(_T.mjGEOM_BOX))
        self.other = np.flatnonzero(~np.isin(types, CLOSED_FORM))  # rows needing mj_geomDistance
        self._radius = size[:, 0]
        self._half = size[:, 1]
        self._box_half = size[self._box]
        self._rbound = model.geom_rbound[self.geoms]
        self._fromto = np.empty(6)

    def closed_form(self, xpos: np.ndarray, xmat: np.ndarray) -> np.ndarray:
        """Clearances of the closed-form shapes, any number of frames at once.

        Args:
            xpos: (..., n, 3) positions of ``geoms`` (world frame, m).
            xmat: (..., n, 9) their rotation matrices, row-major.
        Returns:
            (..., n) clearance (m); NaN in the :attr:`other` rows.
        """
        z = np.full(xpos.shape[:-1], np.nan)
        if len(self._sphere):
            i = self._sphere
            z[..., i] = xpos[..., i, 2] - self._radius[i]
        for i, rounded in ((self._capsule, True), (self._cylinder, False)):
            if not len(i):
                continue
            az = np.abs(xmat[..., i, 8])  # |z component of the local z axis|
            low = xpos[..., i, 2] - self._half[i] * az  # the lower end's centre
            if rounded:
                z[..., i] = low - self._radius[i]
            else:
                # The lower disc's rim: it reaches radius * (horizontal part of the axis) further down.
                z[..., i] = low - self._radius[i] * np.sqrt(np.maximum(0.0, 1.0 - az * az))
        if len(self._box):
            i = self._box
            # The lowest corner: each box axis contributes |its z component| * its half size.
            R_z = np.abs(xmat[..., i, 6:9])  # third row of R: the z components of the local axes
            z[..., i] = xpos[..., i, 2] - (R_z * self._box_half).sum(axis=-1)
        return z

    def __call__(self, data: mujoco.MjData, near: float = 1.0) -> np.ndarray:
        """(n,) clearances now (data after kinematics); shapes without a closed form whose
        bounding sphere is farther than ``near`` from the floor report that bound instead."""
        g = self.geoms
        z = self.closed_form(data.geom_xpos[g], data.geom_xmat[g])
        for i in self.other:
            bound = data.geom_xpos[g[i], 2] - self._rbound[i]
            z[i] = bound if bound > near else self.distance(data, i, near + 1e-3)
        return z

    def distance(self, data: mujoco.MjData, row: int, distmax: float = 1.0) -> float:
        """Exact clearance of ``geoms[row]`` through ``mj_geomDistance`` (capped at distmax)."""
        return mujoco.mj_geomDistance(self.model, data, int(self.geoms[row]), self.floor, distmax, self._fromto)

    def lower_bound(self, xpos: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """(..., len(rows)) a lower bound on the clearance of ``geoms[rows]`` (default all),
        given their positions xpos (..., len(rows), 3): the bounding sphere's bottom."""
        rb = self._rbound if rows is None else self._rbound[rows]
        return xpos[..., 2] - rb
