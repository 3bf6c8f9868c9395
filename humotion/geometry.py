"""Geometry shared by the stages: convex hulls of points seen from above and their edges, and
the points of a geom that can touch a plane."""

from __future__ import annotations

import numpy as np


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(V, 2) CCW convex hull of (N, 2) points (Andrew's monotone chain); collinear points dropped."""
    pts = np.unique(np.round(np.asarray(points, float).reshape(-1, 2), 9), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-12:
            lower.pop()
        lower.append(p)
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-12:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def edge_normals(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals (V, 2) of a CCW convex ``polygon`` (V, 2) and their offsets (V,):
    a point x is inside when ``normals @ x <= offsets`` for every edge."""
    poly = np.asarray(polygon, float)
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1, keepdims=True)
    return normals, (normals * poly).sum(axis=1)


def geom_points(model, g: int) -> tuple[np.ndarray, float]:
    """(P, 3) points of geom ``g`` in its own frame where it can touch a plane, and the radius to
    lower them by: a box's corners, a capsule's cap centres, a sphere's centre, a cylinder's rim,
    a mesh's vertices; another shape, its bounding box corners.

    The physics check's foot points (:class:`humotion.sim.support.FootPoints`) and the IK's
    support polygon (:func:`humotion.retarget.limits.ik_model`) both come from these, so the
    polygon the retarget keeps the CoM in is the one the check measures it against.
    """
    import mujoco

    t, size = int(model.geom_type[g]), model.geom_size[g]
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return np.array([[0.0, 0.0, -size[1]], [0.0, 0.0, size[1]]]), float(size[0])
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.zeros((1, 3)), float(size[0])
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        ring = np.stack([size[0] * np.cos(ang), size[0] * np.sin(ang), np.zeros(8)], 1)
        return np.concatenate([ring + [0, 0, -size[1]], ring + [0, 0, size[1]]]), 0.0
    if t == mujoco.mjtGeom.mjGEOM_MESH:
        mid = model.geom_dataid[g]
        a, n = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
        return np.asarray(model.mesh_vert[a:a + n], float), 0.0
    sx, sy, sz = size  # a box, an ellipsoid and others: the box corners
    return np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)]), 0.0

