"""Static balance as a QP limit: the centre of mass stays over the feet that hold the robot.

:class:`SupportLimit` keeps the ground projection of the whole-body centre of mass inside the
support polygon of the planted feet (the convex hull, seen from above, of the corners of the
part of each sole that bears weight: the points the physics check finds its polygon from),
``margin`` inside its edges: one row per edge, ``n_i . J_com dq <= gain * (b_i - margin -
n_i . com)``, so the CoM approaches an edge no faster than a fraction of its room, and one that
is outside is brought back in. The physics check fails a plan whose CoM leaves the polygon; a
motion the robot will play is retargeted with this limit on (``IkOptions(playback=True)``).

:class:`SupportCentreTask` is the soft side of the same rule: a cost on the distance of the CoM's
ground projection from the centre of that polygon. The limit alone lets the CoM sit at its
margin whenever a key pulls the body (a hand raised out of reach leans the trunk back until the
CoM is at the heel edge), and position servos without balance feedback tip over from there.
With key solutions, the tracking pulls the CoM along the key solutions' own CoM instead
(:func:`humotion.retarget.keyposes.reference_com`, :attr:`SupportCentreTask.target`).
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
        corners: per foot, the geom ids whose centres outline the part of its sole that bears
            weight (the IK model's support spheres, :func:`humotion.retarget.limits.ik_model`).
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


class SupportCentreTask(mink.Task):
    """Cost on the CoM's ground projection away from the centroid of the support polygon.

    Error: (2,) ``com_xy - centre_xy`` (metres); :attr:`feet` as in :class:`SupportLimit`
    (no foot down: zero error, no pull). :attr:`target`, when set, is the (2,) ground point to
    pull to instead of the centroid (the tracking's CoM path through the key solutions).

    Args:
        limit: the :class:`SupportLimit` whose corners and root body this task shares.
        cost: cost per metre of CoM offset (both ground axes).
    """

    def __init__(self, limit: SupportLimit, cost: float):
        super().__init__(cost=np.full(2, float(cost)), gain=1.0, lm_damping=0.0)
        self.limit = limit
        self.feet: tuple[int, ...] = ()
        self.target: np.ndarray | None = None

    def centre(self, data: mujoco.MjData) -> np.ndarray | None:
        """(2,) where the CoM is pulled: :attr:`target` when set, else the centroid of the sole
        corners of :attr:`feet` now; None with no foot down."""
        if not self.feet:
            return None
        if self.target is not None:
            return self.target
        return np.concatenate([data.geom_xpos[self.limit.corners[s], :2] for s in self.feet]).mean(axis=0)

    def compute_error(self, configuration) -> np.ndarray:
        data = configuration.data
        centre = self.centre(data)
        if centre is None:
            return np.zeros(2)
        return data.subtree_com[self.limit.root, :2] - centre

    def compute_jacobian(self, configuration) -> np.ndarray:
        lim = self.limit
        if not self.feet:
            return np.zeros((2, lim.model.nv))
        mujoco.mj_jacSubtreeCom(lim.model, configuration.data, lim._jac, lim.root)
        return lim._jac[:2].copy()
