"""Plane geometry shared by the stages: convex hulls of points seen from above and their edges."""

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
