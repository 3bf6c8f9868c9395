"""Foot contacts, the support polygon and the signed stability margin.

A foot supports the robot where points of its collision geoms are on (or within
``contact_height`` of) the floor. The support polygon is the convex hull, seen from above, of
those points; the stability margin of a point (CoM projection, ZMP) is its signed distance to
the polygon's edge: positive inside, negative outside, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from humotion.geometry import convex_hull, edge_normals, geom_points
from humotion.sim.scene import SIDES, SimRobot


@dataclass
class Support:
    """The support of one frame.

    Attributes:
        polygon: (V, 2) CCW vertices (x, y), metres, world frame; V < 3 for a point or a line,
            V = 0 when nothing touches the floor.
        feet: sides ("left", "right") with at least one point on the floor.
        lowest: (2,) lowest foot-point height of each side (left, right), metres above the floor.
    """

    polygon: np.ndarray
    feet: tuple[str, ...]
    lowest: np.ndarray


class FootPoints:
    """Sample points on the foot geoms of a robot (corners, cap ends, mesh vertices)."""

    def __init__(self, sim: SimRobot):
        m = sim.model
        self.sim = sim
        self.geoms, self.local, self.radius, self.side = [], [], [], []
        for side in SIDES:
            for g in sim.foot_geoms[side]:
                pts, r = geom_points(m, g)
                for p in pts:
                    self.geoms.append(g)
                    self.local.append(p)
                    self.radius.append(r)
                    self.side.append(SIDES.index(side))
        self.geoms = np.array(self.geoms, int)
        self.local = np.array(self.local, float)
        self.radius = np.array(self.radius, float)
        self.side = np.array(self.side, int)

    def world(self, data: mujoco.MjData) -> np.ndarray:
        """(P, 3) world positions of the lowest points (spheres and capsules lowered by radius)."""
        xpos = data.geom_xpos[self.geoms]
        xmat = data.geom_xmat[self.geoms].reshape(-1, 3, 3)
        pts = xpos + np.einsum("pij,pj->pi", xmat, self.local)
        pts[:, 2] -= self.radius
        return pts

    def support(self, data: mujoco.MjData, contact_height: float, floor_z: float = 0.0) -> Support:
        """The support of the configuration in ``data`` (after mj_kinematics)."""
        pts = self.world(data)
        h = pts[:, 2] - floor_z
        on = h <= contact_height
        lowest = np.array([h[self.side == k].min() for k in range(len(SIDES))])
        feet = tuple(s for k, s in enumerate(SIDES) if on[self.side == k].any())
        return Support(polygon=convex_hull(pts[on, :2]), feet=feet, lowest=lowest)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    L = float(ab @ ab)
    t = 0.0 if L == 0 else float(np.clip((p - a) @ ab / L, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def signed_margin(point, polygon: np.ndarray) -> float:
    """Signed distance (metres) of a 2-D ``point`` to the edge of a CCW convex ``polygon``.

    Positive inside, negative outside; for a degenerate polygon (a point or a segment) it is
    minus the distance to it, and ``-inf`` for an empty one.
    """
    p = np.asarray(point, float)[:2]
    poly = np.asarray(polygon, float)
    if len(poly) == 0:
        return -np.inf
    if len(poly) == 1:
        return -float(np.linalg.norm(p - poly[0]))
    if len(poly) == 2:
        return -_segment_distance(p, poly[0], poly[1])
    normals, offsets = edge_normals(poly)
    outward = normals @ p - offsets
    if (outward <= 0).all():
        return float(-outward.max())
    return -min(_segment_distance(p, poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly)))


def shrink_target(point, polygon: np.ndarray, inset: float) -> np.ndarray:
    """The point of ``polygon`` shrunk by ``inset`` nearest to ``point`` (``point`` if already in).

    Used by the repair to pick a CoM target: a point kept ``inset`` metres inside the edge.
    Falls back to the polygon's centroid when it is too small for the inset.
    """
    p = np.asarray(point, float)[:2]
    poly = np.asarray(polygon, float)
    if len(poly) == 0:
        return p
    centroid = poly.mean(axis=0)
    if signed_margin(p, poly) >= inset:
        return p
    if len(poly) < 3 or signed_margin(centroid, poly) <= inset:
        return centroid
    # Bisect along the segment from p toward the centroid (the shrunk polygon is convex).
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if signed_margin(p + mid * (centroid - p), poly) >= inset:
            hi = mid
        else:
            lo = mid
    return p + hi * (centroid - p)
