"""Static balance as a QP limit: the centre of mass stays over the feet that hold the robot.

:class:`SupportLimit` keeps the ground projection of the whole-body centre of mass inside the
support polygon of the planted feet (the convex hull of their sole corners, seen from above),
``margin`` inside its edges: one row per edge, ``n_i . J_com dq <= gain * (b_i - margin -
n_i . com)``, so the CoM approaches an edge no faster than a fraction of its room, and one that
is outside is brought back in. The physics check fails a plan whose CoM leaves the polygon; a
motion the robot will play is retargeted with this limit on (``IkOptions(playback=True)``).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink import Constraint

from humotion.geometry import convex_hull, edge_normals


class SupportLimit(mink.Limit):
    """CoM projection inside the support polygon of the feet in :attr:`feet`.

    Args:
        model: MuJoCo model.
        root_body: the robot's root body (its subtree's CoM is the robot's).
        corners: per foot, the geom ids whose centres outline its sole (the IK model's sole
            corner spheres).
        margin: how far inside the polygon's edges the CoM is kept, metres.
        gain: fraction of its room to an edge the CoM may close in one solve.
    """

    def __init__(self, model: mujoco.MjModel, root_body: str, corners: list[list[int]],
                 margin: float = 0.015, gain: float = 0.5):
        self.model = model
        self.root = model.body(root_body).id
        self.corners = [np.asarray(c, int) for c in corners]
        self.margin = float(margin)
        self.gain = float(gain)
        self.feet: tuple[int, ...] = ()  # indices into corners of the feet holding the robot now
        self._jac = np.zeros((3, model.nv))

    def polygon(self, data: mujoco.MjData) -> np.ndarray:
        """(V, 2) CCW support polygon of :attr:`feet` now (V < 3: none)."""
        if not self.feet:
            return np.zeros((0, 2))
        return convex_hull(np.concatenate([data.geom_xpos[self.corners[s], :2] for s in self.feet]))

    def compute_qp_inequalities(self, configuration, dt):
        del dt
        data = configuration.data
        poly = self.polygon(data)
        if len(poly) < 3:
            return Constraint()
        normals, offsets = edge_normals(poly)  # inside: n . x <= offset
        com = data.subtree_com[self.root, :2]
        mujoco.mj_jacSubtreeCom(self.model, data, self._jac, self.root)
        G = normals @ self._jac[:2]
        h = self.gain * (offsets - self.margin - normals @ com)
        return Constraint(G=G, h=h)
